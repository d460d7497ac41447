# What lost commands and an outage do (docs/studies.md, "The link"; scripts/link_study.py): the 1.4 kg load, the
# paper's step and gains, both laws, command loss 0 ... 50 % x one outage from 1.0 s of 0 ... 100 ms (the drive's
# watchdog trips beyond its 50 ms). 2 x 11 x 11 = 242 scenarios of 3 s.
duration: 3.0
case: load
axes:
  controller.mode: [robust, adaptive]
  link.command_loss: {from: 0.0, to: 0.5, count: 11}
  link.outage_ends: [[1.0001], [1.01], [1.02], [1.03], [1.04], [1.05], [1.06], [1.07], [1.08], [1.09], [1.1]]
fixed:
  link.outage_starts: [1.0]
