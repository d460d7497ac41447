"""The simulated plant of the slider-crank drive: plant_node, its parameters and files (the physics is sc_model)."""
