# The paper's test cases (section 5): what the plant has and the nominal model lacks.
# Each case is a set of plant_node parameter values; the controllers keep the nominal model.
# The launcher's --case choices are these names, in this order; the first is its default.
nominal:
  load_mass: 0.0          # m3 = 1.8 kg
  external_force: 0.0     # F_E = 0 N
load:
  load_mass: 1.4          # m3 = 1.8 + 1.4 kg (parametric variation)
  external_force: 0.0
load_disturbance:
  load_mass: 1.4
  external_force: 5.0     # F_E = 5 N
