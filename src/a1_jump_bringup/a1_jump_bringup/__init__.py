"""The node graphs, their launch files and venv runner, and the ``a1-jump`` command.

Also ``a1-jump run`` (the graph, or the headless lockstep harness), ``a1-jump eval``, the
lifecycle client, and MCAP recording, plots and replay (``a1-jump plot``, ``a1-jump replay``).
"""
