"""The node graphs, their launch files and venv runner, and the ``a1-jump`` command.

Also ``a1-jump run`` (the graph, or the headless lockstep harness), ``a1-jump eval`` and the
lifecycle client; MCAP recording and replay are not built yet.
"""
