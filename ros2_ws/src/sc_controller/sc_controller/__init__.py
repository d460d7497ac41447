"""Field-oriented current loop and computed-torque position controller: pure laws and nodes."""
