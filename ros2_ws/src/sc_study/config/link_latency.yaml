# What the controller's link's latency does to each law (docs/studies.md, "The link"; scripts/link_study.py): the
# 1.4 kg load, the paper's step and the 1 Hz reciprocation over its stroke, both laws with the paper's gains
# (lambda_e 10, K 0.5) and a fast set (lambda_e 30, K 5), latency 0 and 1 ... 200 ms log-spaced: where each keeps
# its 0.5 mm promise (the step's final error, the reciprocation's RMS) and where it loses stability (the metric
# `unstable`, sc_model/metrics.py). 2 x 2 x 2 x 2 x 13 = 208 scenarios of 5 s.
duration: 5.0
case: load
axes:
  controller.mode: [robust, adaptive]
  controller.lambda_e: [10.0, 30.0]
  controller.k_gain: [0.5, 5.0]
  motion.profile: [step, reciprocate]
  link.latency: [0.0, 0.001, 0.00155, 0.0024, 0.00372, 0.00577, 0.00894, 0.01387, 0.0215, 0.03334, 0.0517, 0.08017,
                 0.1243, 0.2]
fixed:
  motion.target_position: 0.4425   # the reciprocation: between the initial 0.343 m and here
  motion.duration: 1.0             # its period [s]
