# The paper's six runs as a study: robust and adaptive x nominal, +1.4 kg, +1.4 kg and 5 N (section 5).
duration: 3.0
case: nominal
axes:
  controller.mode: [robust, adaptive]
  plant.load_mass: [0.0, 1.4]
  plant.external_force: [0.0, 5.0]
