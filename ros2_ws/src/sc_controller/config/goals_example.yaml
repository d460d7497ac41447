# Scripted MoveSlider goals (run_system.py --goals, reference_loop --goals): a list, each goal's simulated
# start time [s] and its fields (sc_interfaces/action/MoveSlider.action; omitted fields take their defaults).
# Every goal is sent before the run starts and begins at the first position sample at or after its time,
# from where the slider is then: a lock-step run with goals is deterministic.
#
# From rest at X = 0.343 m (the paper's initial position; run with controller.target_position=0.3431 so
# that the slider holds there until the first goal):
- time: 0.5                    # the paper's stroke as a minimum-jerk move, 0.343 -> 0.4425 m in 0.5 s
  target_position: 0.4425
  duration: 0.5
- time: 1.5                    # then back and forth over it at 1 Hz, two cycles
  profile: reciprocate
  target_position: 0.343
  duration: 1.0
  cycles: 2
