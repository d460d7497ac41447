# Parameters of the position controller (paper sections 3-4) and of the FOC current loop.
# Each holds its own model of the plant: the position controller's nominal model (eqns 22-23) and
# the motor model the current loop is designed on. Their defaults are the paper's nominal plant
# (the values of sc_plant's plant.yaml with no load and F_E = 0, a test holds them equal): in the
# paper's cases the uncertainty is what the plant has and the model lacks.
/**/position_controller_node:  # in any namespace (-r __ns:=/axis1)
  ros__parameters:
    mode: adaptive              # robust (eqn 38) | adaptive (eqn 42) | cascade (P-PI with feed-forward, beside the paper)
    lambda_e: 10.0              # lambda_e [1/s], paper eqn 58
    k_gain: 0.5                 # K [A s/rad] (assumed: illegible; gives a peak iq* near 5 A on the 0.1 m step)
    eta_beta: 1.0               # eta_beta, paper eqns 48-49 (unit gains)
    eta_gamma: 1.0              # eta_gamma
    target_position: 0.4425     # slider target X* [m]: theta* = 5.760 rad, the paper's 0.1 m stroke
    current_limit: 8.0          # |iq*| limit [A] (assumed: about twice the 3.9 A rating), below drive_current_limit
    mode_switch_fade: 0.1       # [s] a change of mode fades in over this time: no step in iq* (bumpless)
    cascade_kp: 4.0             # the cascade: omega* = d theta_d/dt + kp (theta_d - theta) [1/s]
    cascade_kv: 1.2             # iq* = kv (omega* - theta_dot) + I + i_ff [A s/rad]
    cascade_ki: 4.0             # dI/dt = ki (omega* - theta_dot) [A/rad]; I held while saturated, within current_limit
    cascade_feedforward: true   # i_ff: the trajectory's current through the nominal model (eqn 23 solved for u)
    latency_compensation: false # beyond the paper: the law acts on the state predicted for when its command applies,
                                # the nominal model over the link's known latency (link.latency + link.jitter/2)
    latency_compensation_scale: 1.0  # the latency the predictor assumes, as a multiple of the link's known one
                                # (defaults: the robust law's position and speed gains near the target, K lambda_e
                                # = kv kp = 5 A/rad, alpha lambda_e + K ~ kv; the speed loop 4x the position loop)
    drive_current_limit: 12.0   # the power stage's over-current trip [A] (sc_plant plant.yaml): read-only
    branch_angle: 4.712         # a crank angle on the half-turn the motion stays in (eqn 83's branch) until
                                # the first sample; then the measured angle's [rad]
    lockstep: true              # answer every /joint_states sample (false: real time, newest sample only)
    use_sim_time: true          # its clock follows the plant's /clock (rclpy's parameter)
    expected_command_subscribers: 1   # subscribers of /drive/current_command to wait for (FOC [+ recorder])
    expected_state_subscribers: 0     # subscribers of /controller/state to wait for ([recorder])
    speed_filter_time_constant: 0.0   # [s] > 0: the crank speed from the measured angle by a filtered difference
                                      # (an encoder's); 0: the joint's measured velocity (read-only)
    scheduled_parameters: ""    # scripted changes, JSON [[time s, {name: value}], ...] (run_system --events)
    nominal:                    # the nominal model theta'' = f_n + G_n u + W_n (eqns 22-23), paper eqns 11, 56-57
      crank_mass: 3.64          # m1 [kg]
      rod_mass: 1.18            # m2 [kg]
      slider_mass: 1.8          # m3 [kg]
      rod_length: 0.305         # l [m]
      slider_offset: 0.055      # l' [m]
      crank_disc_radius: 0.12   # R [m]
      crank_pin_radius: 0.1     # r [m]
      friction_coefficient: 0.1 # mu [-]
      friction_velocity: 1.0e-4 # v_eps of the friction law [m/s]
      gravity: 9.81             # g [m/s^2]
      gear_ratio: 1.0           # n [-]
      torque_constant: 0.6732   # Kt [N m/A]
      rotor_inertia: 6.2e-3     # Jm [N m s^2]
      rotor_damping: 1.53e-3    # Bm [N m s/rad]
      pole_pairs: 2             # P
      stator_resistance: 1.5    # Rs [ohm]
      d_inductance: 6.0e-3      # Ld [H]
      q_inductance: 6.0e-3      # Lq [H]
      dc_bus_voltage: 311.0     # Vdc [V]
/**/foc_node:
  ros__parameters:
    current_bandwidth: 500.0    # closed-loop current bandwidth [Hz]; PI by pole-zero cancellation
    kp: 0.0                     # PI proportional gain [V/A]; 0 = from current_bandwidth
    ki: 0.0                     # PI integral gain [V/(A s)]; 0 = from current_bandwidth
    voltage_limit: 179.0        # |v_dq| limit [V] (the inverter's Vdc/sqrt(3) = 179.6 V also applies)
    lockstep: true              # wait for the current command at position ticks (false: real time)
    use_sim_time: true          # its clock follows the plant's /clock (rclpy's parameter)
    command_timeout: 10.0       # lock-step: wall-clock seconds to wait for a current command [s]
    command_watchdog: 0.05      # no current command came due for this long [s] -> iq* ramps to 0 (latched)
    ramp_rate: 2000.0           # [A/s] of that ramp to zero (5 A in 2.5 ms)
    expected_pwm_subscribers: 1 # subscribers of /drive/pwm_command to wait for (plant [+ recorder])
    command_publisher_node: position_controller_node  # /drive/current_command is accepted from this node only
    autostart: true             # configure and activate at start (false: run_system or lifecycle.py drives it)
    scheduled_parameters: ""    # scripted changes, JSON [[time s, {name: value}], ...] (run_system --events)
    motor:                      # the motor model of the PI design and the decoupling feed-forward
      stator_resistance: 1.5    # Rs [ohm]
      d_inductance: 6.0e-3      # Ld [H]
      q_inductance: 6.0e-3      # Lq [H]
      torque_constant: 0.6732   # Kt [N m/A], for lambda_m = Kt / (1.5 P)
      pole_pairs: 2             # P
