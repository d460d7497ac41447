"""The whole drive system: the composed executable (plant, FOC and controller in one process) and the
single-process reference loop that chains the same pure functions without ROS."""
