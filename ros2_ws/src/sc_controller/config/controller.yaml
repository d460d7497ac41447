# Parameters of the position controller (paper sections 3-4) and the FOC current loop.
# The nominal plant model both use is sc_plant's config/plant.yaml (nominal condition).
position_controller_node:
  ros__parameters:
    mode: adaptive              # robust (eqn 38) | adaptive (eqn 42)
    lambda_e: 10.0              # lambda_e [1/s], paper eqn 58
    k_gain: 0.5                 # K [A s/rad] (assumed: illegible; gives a peak iq* near 5 A on the 0.1 m step)
    eta_beta: 1.0               # eta_beta, paper eqns 48-49 (unit gains)
    eta_gamma: 1.0              # eta_gamma
    target_position: 0.4425     # slider target X* [m]: theta* = 5.760 rad, the paper's 0.1 m stroke
    current_limit: 8.0          # |iq*| limit [A] (assumed: about twice the 3.9 A rating)
    lockstep: true              # answer every /joint_states sample (false: real time, newest sample only)
    expected_command_subscribers: 1   # subscribers of /drive/current_command to wait for (FOC [+ recorder])
    expected_state_subscribers: 0     # subscribers of /controller/state to wait for ([recorder])
foc_node:
  ros__parameters:
    current_bandwidth: 500.0    # closed-loop current bandwidth [Hz]; PI by pole-zero cancellation
    kp: 0.0                     # PI proportional gain [V/A]; 0 = from current_bandwidth
    ki: 0.0                     # PI integral gain [V/(A s)]; 0 = from current_bandwidth
    voltage_limit: 179.0        # |v_dq| limit [V] (the inverter's Vdc/sqrt(3) = 179.6 V also applies)
    lockstep: true              # wait for the current command at position ticks (false: real time)
    command_timeout: 10.0       # lock-step: wall-clock seconds to wait for a current command [s]
    command_watchdog: 0.05      # real time: no new current command for this long [s] -> iq* ramps to 0 (latched)
    ramp_rate: 2000.0           # [A/s] of that ramp to zero (5 A in 2.5 ms)
    expected_pwm_subscribers: 1 # subscribers of /drive/pwm_command to wait for (plant [+ recorder])
    command_publisher_node: position_controller_node  # /drive/current_command is accepted from this node only
