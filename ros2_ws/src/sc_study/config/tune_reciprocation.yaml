# Shipped tuning problem 2 (study.py --tune): the three laws' gains for tracking the 1 Hz reciprocation of the goals
# example (0.343 <-> 0.4425 m from rest, to the end of the run) in the paper's three cases (no load; the 1.4 kg load;
# the load and +5 N) and the force without the load, measured by a 4096-count encoder, the worst RMS tracking error
# over 3 s, never a trip, within a current budget of 6 A.
mode: [robust, adaptive, cascade]    # each law tuned in turn over the same scenarios (runs/tune/<law>/)
gains:
  robust:
    controller.lambda_e: {low: 1.0, high: 100.0, log: true}     # [1/s]
    controller.k_gain: {low: 0.05, high: 20.0, log: true}       # [A s/rad]
  adaptive:
    controller.lambda_e: {low: 1.0, high: 100.0, log: true}     # [1/s]
    controller.k_gain: {low: 0.05, high: 20.0, log: true}       # [A s/rad]
    controller.eta_beta: {low: 0.01, high: 100.0, log: true}
    controller.eta_gamma: {low: 0.01, high: 100.0, log: true}
  cascade:
    controller.cascade_kp: {low: 1.0, high: 100.0, log: true}    # [1/s]
    controller.cascade_kv: {low: 0.2, high: 20.0, log: true}     # [A s/rad]
    controller.cascade_ki: {low: 0.1, high: 500.0, log: true}    # [A/rad]
scenarios:
  duration: 3.0
  case: nominal
  axes:
    plant.load_mass: [0.0, 1.4]
    plant.external_force: [0.0, 5.0]
  fixed:
    plant.encoder_resolution: 4096             # a real drive's measurement: 4096 counts per revolution, the speed
    controller.speed_filter_time_constant: 0.002   # from it by a 2 ms filtered difference (what limits the gains)
    motion.profile: reciprocate
    motion.target_position: 0.4425
    motion.duration: 1.0
    motion.cycles: 0
objective: {metric: rms_tracking_error, aggregate: max}
constraints:
  tripped: false
  diverged: false
  peak_iq_ref: {max: 6.0}
search: {generations: 20, population: 16, seed: 1, sigma: 0.3}
