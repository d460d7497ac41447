# Parameters of the plant: PM synchronous motor drive + slider-crank mechanism.
# This file is the single source of the physical values: the plant node loads it, and the
# controllers' nominal model loads the same file (with load_mass = external_force = 0).
# Provenance (see README "Parameters"): paper eqns 11, 56, 57; "assumed" where illegible.
/**/plant_node:  # in any namespace (-r __ns:=/axis1)
  ros__parameters:
    # Mechanism, paper eqns 56-57.
    crank_mass: 3.64            # m1, rotating disc [kg]
    rod_mass: 1.18              # m2, connecting rod [kg]
    slider_mass: 1.8            # m3, slider, nominal [kg]
    rod_length: 0.305           # l [m]
    slider_offset: 0.055        # l', pin B to the slider's mass centre [m]
    crank_disc_radius: 0.12     # R [m]
    crank_pin_radius: 0.1       # r, O to crank pin A [m]
    friction_coefficient: 0.1   # mu, dry friction slider/foundation [-] (changeable at run time)
    friction_velocity: 1.0e-4   # v_eps of the tanh regularisation of sgn(dx_B/dt) [m/s] (assumed)
    gravity: 9.81               # g [m/s^2]
    gear_ratio: 1.0             # n, motor turns per crank turn (assumed: illegible in the paper)
    # PM synchronous motor, paper eqn 11 and section 2.1.
    torque_constant: 0.6732     # Kt [N m/A]
    rotor_inertia: 6.2e-3       # Jm [N m s^2] (exponent illegible; -3 assumed)
    rotor_damping: 1.53e-3      # Bm [N m s/rad] (exponent illegible; -3 assumed)
    pole_pairs: 2               # P (four-pole motor)
    stator_resistance: 1.5      # Rs [ohm] (assumed, typical of a 750 W servo)
    d_inductance: 6.0e-3        # Ld [H] (assumed)
    q_inductance: 6.0e-3        # Lq [H] (assumed)
    dc_bus_voltage: 311.0       # Vdc [V] (assumed: rectified 3-phase 220 V)
    # Uncertainties of the paper's cases (changeable at run time).
    load_mass: 0.0              # mass added to the slider [kg]
    external_force: 0.0         # F_E on the slider along +x [N]
    # Initial state (paper section 5).
    initial_crank_angle: 4.712  # theta(0) [rad]
    # Timing (read-only while running).
    current_loop_rate: 5000.0   # PWM / current-loop rate, 1/Tc [Hz] (paper: 5 kHz switching)
    position_loop_rate: 1000.0  # /joint_states and controller rate [Hz] (1 ms control period)
    clock_rate: 1000.0          # /clock publication rate [Hz]
    rk4_substeps: 2             # RK4 sub-steps per current-loop period
    lockstep: true              # true: wait for every command (deterministic); false: real time
    actuation_delay: false      # lock-step: true applies the duties answering sample k over [t_k+1, t_k+2), as a
                                # digital drive's one-sample delay (the plant integrates while the FOC computes)
    step_timeout: 10.0          # lock-step: wall-clock seconds to wait for a command before failing [s]
    start_timeout: 0.0          # wall-clock seconds to wait for every peer before the first step, 0 = no limit [s]
    expected_state_subscribers: 1   # subscribers of /drive/state to wait for before step 0 (FOC [+ recorder])
    expected_joint_subscribers: 1   # subscribers of /joint_states to wait for (controller [+ recorder])
    expected_clock_subscribers: 0   # subscribers of /clock to wait for ([recorder])
    expected_report_subscribers: 0  # subscribers of /run_report to wait for ([run_system])
    # Protection of the power stage (read-only; sc_plant/protection.py).
    drive_current_limit: 12.0   # over-current trip: peak phase current [A] (controller's iq* limit: 8 A)
    pwm_watchdog: 0.0004        # real time: trip when PWM commands stop for longer than this [s] (2 periods)
    pwm_publisher_node: foc_node  # /drive/pwm_command is accepted from this node's writer only
    autostart: true             # configure and activate at start (false: run_system or lifecycle.py drives it)
    scheduled_parameters: ""    # scripted changes, JSON [[time s, {name: value}], ...] (run_system --events)
    duration: 0.0               # stop after this much simulated time, 0 = run until shut down [s]
    # Sensors (read-only; sc_model/sensors.py): 0 = ideal, the measurements are the state's.
    encoder_resolution: 0       # encoder counts per crank revolution (the crank and electrical angles)
    linear_scale_resolution: 0.0  # linear scale step of the slider position [m]
    current_noise: 0.0          # standard deviation of the seeded noise on each phase current [A]
    noise_seed: 1               # seed of that noise
