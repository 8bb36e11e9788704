"""The node graphs, their launch files and venv runner, and the ``a1-jump`` command.

A lockstep harness and MCAP recording and replay are to come.
"""
