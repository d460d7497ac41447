"""Pure physics of the PM synchronous motor drive and slider-crank mechanism (no ROS imports)."""
