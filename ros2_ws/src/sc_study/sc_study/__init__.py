"""Robustness studies: many scenarios of the closed loop at once, on the nodes' model and law functions."""
