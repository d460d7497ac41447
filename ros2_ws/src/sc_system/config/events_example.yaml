# Scripted events (run_system.py --events, reference_loop --events; sc_system/events.py): at simulated times,
# parameter changes on any node (set: NODE.NAME: VALUE, run-time parameters) and outages of the controller's link
# (outage: SECONDS, both directions lost). With sc_controller's goals_example.yaml (a move at 0.5 s, then the
# slider reciprocating at 1 Hz from 1.5 s to 3.5 s):
#   run_system.py --goals .../goals_example.yaml --events .../events_example.yaml --param controller.target_position=0.3431 --duration 4
- time: 1.5                    # the 1.4 kg load put on the slider as it starts to reciprocate
  set: {plant.load_mass: 1.4}
- time: 2.5                    # a 30 ms outage of the link: below the drive's 50 ms watchdog, the last command held
  outage: 0.03
