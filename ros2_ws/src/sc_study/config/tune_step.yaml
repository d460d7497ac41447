# Shipped tuning problem 1 (study.py --tune): the three laws' gains for the paper's 0.1 m step, judged over a 5 x 5
# grid of the load x force map (0-5 kg x -10 ... +10 N: its corners, edges and middle), the worst |final error|
# after 3 s, never a trip, the command at most 7.9 A (below current_limit 8 A: no saturation). The full 21 x 21
# map before and after: docs/studies.md, "Tuning".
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
    controller.cascade_kp: {low: 1.0, high: 40.0, log: true}     # [1/s]
    controller.cascade_kv: {low: 0.2, high: 10.0, log: true}     # [A s/rad]
    controller.cascade_ki: {low: 0.1, high: 200.0, log: true}    # [A/rad]
scenarios:
  duration: 3.0
  case: nominal
  axes:
    plant.load_mass: {from: 0.0, to: 5.0, count: 5}
    plant.external_force: {from: -10.0, to: 10.0, count: 5}
objective: {metric: final_error, aggregate: max}
constraints:
  tripped: false
  diverged: false
  peak_iq_ref: {max: 7.9}
search: {generations: 20, population: 16, seed: 1, sigma: 0.3}
maps:                                 # the shipped and the tuned gains over the whole 21 x 21 map (load_force.yaml's)
  duration: 3.0
  case: nominal
  axes:
    plant.load_mass: {from: 0.0, to: 5.0, count: 21}
    plant.external_force: {from: -10.0, to: 10.0, count: 21}
