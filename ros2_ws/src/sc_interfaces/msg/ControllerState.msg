# Internal state of the position controller at one position-loop sample.
# header.stamp: the stamp of the /joint_states sample the command was computed from.
std_msgs/Header header

string mode                   # "robust" (eqn 38), "adaptive" (eqn 42) or "cascade" (P-PI, feed-forward)
float64 target_position       # slider target X* [m]
float64 target_crank_angle    # theta* from eqn 83 [rad]
float64 crank_angle           # measured theta [rad]
float64 slider_position       # measured X [m]
float64 error                 # e = theta - theta_d, eqn 29 [rad]
float64 error_rate            # de/dt [rad/s]
float64 sliding_surface       # S = de/dt + lambda_e e, eqn 30 [rad/s]
float64 beta_hat              # beta (robust, cascade) or its estimate (adaptive), eqn 48 [A s^2/rad]
float64 gamma_hat             # gamma (robust, cascade) or its estimate (adaptive), eqn 49 [A]
float64 iq_ref_unsaturated    # u before the current limit [A]
float64 iq_ref                # applied command after the current limit [A]
float64 lambda_e              # gain in force [1/s]
float64 k_gain                # gain in force K [A s/rad]
float64 eta_beta              # adaptation gain in force
float64 eta_gamma             # adaptation gain in force
float64 current_limit         # |iq*| limit in force [A]
