"""The topic names of the system (one place; the recorder's table of types is sc_bag.topics).

The loop's topics are relative: they resolve in the node's namespace, so that ``-r __ns:=/axis1``
moves a whole axis (its /axis1/drive/state, /axis1/clock, ...), and two axes run side by side in one
domain. /diagnostics, /rosout and /parameter_events are the ROS graph's own, absolute.
"""

TOPIC_DRIVE_STATE = "drive/state"
TOPIC_PWM = "drive/pwm_command"
TOPIC_JOINTS = "joint_states"
TOPIC_CURRENT_COMMAND = "drive/current_command"
TOPIC_CONTROLLER_STATE = "controller/state"
TOPIC_CLOCK = "clock"  # the time master's: every use_sim_time node of the namespace follows it
TOPIC_RUN_REPORT = "run_report"
TOPIC_MOVE_SLIDER = "position_controller_node/move_slider"  # the controller's ~/move_slider action
TOPIC_DIAGNOSTICS = "/diagnostics"
