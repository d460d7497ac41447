# What the drive's power stage measures at one current-loop sample (plant -> foc).
# header.stamp: simulated time t_k of the sample.
std_msgs/Header header

float64 i_a                 # phase current a [A]
float64 i_b                 # phase current b [A]
float64 i_c                 # phase current c [A]
float64 electrical_angle    # encoder electrical angle theta_e = P * n * theta, wrapped to [0, 2 pi) [rad]
float64 rotor_speed         # motor shaft speed omega_r = n * dtheta/dt [rad/s]
float64 dc_bus_voltage      # Vdc [V]
float64 v_a                 # phase voltage a applied over the previous period [V]
float64 v_b                 # phase voltage b [V]
float64 v_c                 # phase voltage c [V]
float64 torque              # electromagnetic torque tau_e [N m]
bool position_tick          # true when a /joint_states sample with the same stamp was published:
                            # in lock-step the FOC then waits for the /drive/current_command answering it
uint8 fault                 # FAULT_* code below
string fault_reason         # empty when fault == FAULT_NONE

uint8 FAULT_NONE = 0
uint8 FAULT_COMMAND_TIMEOUT = 1
uint8 FAULT_OVERCURRENT = 2
