"""Launch files, the venv process runner, the headless lockstep harness, MCAP recording and replay, and the a1-jump command."""
