# As events_example.yaml, with an 80 ms outage: longer than the drive's 50 ms communication-loss watchdog, which
# trips at 2.5492 s (the last command came due at 2.499 s); iq* ramps to zero and the drive stays latched (exit 3).
- time: 1.5
  set: {plant.load_mass: 1.4}
- time: 2.5
  outage: 0.08
