# The shipped default study (make demo): up to what load and external force does each controller end
# within 0.5 mm of the paper's target? Load 0-5 kg x force -10 ... +10 N, robust vs adaptive, 21 x 21 each,
# the paper's step, 3 s each (2 x 441 = 882 scenarios).
duration: 3.0
case: nominal
axes:
  controller.mode: [robust, adaptive]
  plant.load_mass: {from: 0.0, to: 5.0, count: 21}
  plant.external_force: {from: -10.0, to: 10.0, count: 21}
