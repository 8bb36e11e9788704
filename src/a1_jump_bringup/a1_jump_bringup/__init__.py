"""Launch files, the venv runner, the lockstep harness, MCAP record/replay and the a1-jump CLI."""
