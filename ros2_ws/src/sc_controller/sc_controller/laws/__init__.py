"""Pure control laws (no ROS imports): FOC, space-vector PWM, robust / adaptive computed torque."""
