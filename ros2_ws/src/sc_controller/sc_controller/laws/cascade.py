"""The industrial cascade, beside the paper's laws: what every servo drive ships (a P loop on the crank angle, a PI
loop on its speed, feed-forward of the trajectory through the nominal model).

    omega* = theta_dot_d + kp (theta_d - theta)                                    speed command [rad/s]
    iq*    = kv (omega* - theta_dot) + I + i_ff, limited to +-current_limit        [A]
    I_k    = I_k-1 + ki (t_k - t_k-1) (omega* - theta_dot)_k-1                     forward Euler on the stamps
    i_ff   = (theta_ddot_d - f_n - W_n) / G_n  at (theta_d, theta_dot_d)           (eqn 23 solved for u)
           = (J_n(theta_d) theta_ddot_d + the speed, friction and centripetal terms there) / (n Kt)

The feed-forward is evaluated on the trajectory, not on the measured state: it is not a feedback linearisation
(that is the paper's law, eqns 38 and 42). The integral I is kept in amperes (a change of ki moves no command);
anti-windup: it holds over an interval whose command was saturated or not applied, and stays within
+-current_limit. The mode logic and the switches between the laws: sc_controller.laws.position.
"""

from __future__ import annotations

import numpy as np
from sc_model.kernel import kernel

from sc_controller.laws.computed_torque import nominal_model


@kernel
def speed_error(theta_dot: float, error: float, target_crank_speed: float, cascade_kp: float) -> float:
    """omega* - theta_dot [rad/s], omega* = theta_dot_d + kp (theta_d - theta); ``error`` = theta - theta_d [rad]."""
    return (target_crank_speed - cascade_kp * error) - theta_dot


@kernel
def cascade_feedforward(target_crank_angle: float, target_crank_speed: float, target_crank_acceleration: float,
                        nominal: np.ndarray) -> float:
    """i_ff [A]: the current the nominal model needs to follow the trajectory at (theta_d, theta_dot_d,
    theta_ddot_d) [rad, rad/s, rad/s^2] (``nominal``: sc_model.plant.pack of the nominal parameters)."""
    model = nominal_model(target_crank_angle, target_crank_speed, nominal)
    return (target_crank_acceleration - model.f_n - model.w_n) / model.g_n


@kernel
def advanced_integral(integral: float, previous_speed_error: float, dt: float, cascade_ki: float,
                      current_limit: float) -> float:
    """I after ``dt`` [s] of the previous sample's speed error [rad/s], within +-current_limit [A]."""
    advanced = integral + cascade_ki * dt * previous_speed_error
    return min(current_limit, max(-current_limit, advanced))


@kernel
def cascade_command(speed_error: float, integral: float, feedforward: float, cascade_kv: float) -> float:
    """u = kv (omega* - theta_dot) + I + i_ff [A], before the current limit."""
    return cascade_kv * speed_error + integral + feedforward
