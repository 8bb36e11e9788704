"""Single-rigid-body jump MPC (OSQP) and the 30 Hz MPC node."""
