"""Single-rigid-body MPC of the jump (OSQP) and the 30 Hz MPC node publishing force-compensation torques."""
