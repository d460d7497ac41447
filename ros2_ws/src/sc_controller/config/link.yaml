# The controller's link: the network between the drive and the position controller (sc_model.link,
# docs/model.md "The link"). Its two ends hold it: foc_node (the drive's end: the delay line, lost commands,
# the watchdog counting from a command's due time) and position_controller_node (lost samples get no answer).
# Both must have the same values: load this file (or your own, keyed /** as this one) into both, or set
# run_system's --param link.NAME=VALUE, which sets both. Defaults: the ideal link (every run's bits unchanged).
/**:
  ros__parameters:
    link:
      latency: 0.0          # [s] the command answering the sample t_k applies from t_k + latency + jitter_k
      jitter: 0.0           # [s] jitter_k uniform in [0, jitter), seeded
      sample_loss: 0.0      # probability that a joint sample is lost (seeded): no answer, no change of the law
      command_loss: 0.0     # probability that a current command is lost (seeded): never applied
      outage_starts: []     # [s] of simulated time: both directions lost from each start ...
      outage_ends: []       # [s] ... to its end (one per start, after it)
      seed: 1               # of the draws: each a pure function of (seed, direction, stamp)
