"""Plant of the slider-crank drive: pure physics in ``sc_plant.model``, the ROS node beside it."""
