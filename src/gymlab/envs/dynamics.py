"""The one source of the CartPole and Acrobot physics, written against an array namespace `xp`.

`xp` is `jax.numpy` (the JAX envs), `numpy` (batches of states) or `PY` (one state as Python floats, the
Gymnasium classes). A namespace needs `cos`, `sin`, `where`, `minimum` and `maximum`. The order of the
floating-point operations follows Gymnasium's classic-control environments, so that with float64 inputs
the results are the same bit for bit (written from the equations; see tests/envs for the proof).
States are tuples of components; parameters are any object with the fields of the envs' `EnvParams`.
"""

from __future__ import annotations

import math
import types

import numpy as np


def _py_where(condition, if_true, if_false):
    """`where` for Python scalars."""
    return if_true if condition else if_false


def _python_scalar_namespace() -> types.SimpleNamespace:
    """Python floats with `math`'s cos/sin where they equal numpy's float64 ufuncs, else numpy's."""
    probe = np.linspace(-40.0, 40.0, 4001)
    same = all(
        np.array_equal(np_fn(probe), np.array([math_fn(v) for v in probe.tolist()]))
        for np_fn, math_fn in ((np.cos, math.cos), (np.sin, math.sin))
    )
    if same:
        cos, sin = math.cos, math.sin
    else:  # e.g. a numpy built with other SIMD kernels than the C library's
        def cos(v):
            return float(np.cos(v))

        def sin(v):
            return float(np.sin(v))
    return types.SimpleNamespace(cos=cos, sin=sin, where=_py_where, minimum=min, maximum=max)


PY = _python_scalar_namespace()
"""Namespace for one state held as Python floats: fast and equal to numpy float64 arithmetic."""


# --- helpers ---------------------------------------------------------------------------------------

WRAP_ITERATIONS = 3
"""Array `wrap` adds or subtracts the period at most this many times (Python scalars: unbounded)."""


def wrap(x, low, high, xp):
    """Wrap `x` into [low, high] by repeatedly adding/subtracting the period, like the reference loop.

    For arrays the loop is unrolled `WRAP_ITERATIONS` times, which is exact for |x| < low + 4 periods
    (an Acrobot RK4 step moves an angle by far less than a period).
    """
    period = high - low
    if isinstance(x, (float, int)):
        while x > high:
            x = x - period
        while x < low:
            x = x + period
        return x
    for _ in range(WRAP_ITERATIONS):
        x = xp.where(x > high, x - period, x)
        x = xp.where(x < low, x + period, x)
    return x


def bound(x, low, high, xp):
    """Clip `x` to [low, high] as min(max(x, low), high)."""
    return xp.minimum(xp.maximum(x, low), high)


def rk4(derivs, y, dt):
    """One classic Runge-Kutta-4 step of size `dt` for `y`, a tuple of components, `derivs(y) -> tuple`."""
    half = dt / 2.0
    k1 = derivs(y)
    k2 = derivs(tuple(yi + half * ki for yi, ki in zip(y, k1, strict=True)))
    k3 = derivs(tuple(yi + half * ki for yi, ki in zip(y, k2, strict=True)))
    k4 = derivs(tuple(yi + dt * ki for yi, ki in zip(y, k3, strict=True)))
    sixth = dt / 6.0
    return tuple(
        yi + sixth * (a + 2 * b + 2 * c + d) for yi, a, b, c, d in zip(y, k1, k2, k3, k4, strict=True)
    )


# --- CartPole (Barto, Sutton & Anderson 1983; equations as in Florian 2007) -----------------------


def cartpole_step(state, action, p, xp):
    """Next (x, x_dot, theta, theta_dot) after pushing left (action 0) or right (1) for one `p.tau`."""
    x, x_dot, theta, theta_dot = state
    force = xp.where(action == 1, p.force_mag, -p.force_mag)
    costheta = xp.cos(theta)
    sintheta = xp.sin(theta)
    total_mass = p.masspole + p.masscart
    polemass_length = p.masspole * p.length
    temp = (force + polemass_length * (theta_dot * theta_dot) * sintheta) / total_mass
    thetaacc = (p.gravity * sintheta - costheta * temp) / (
        p.length * (4.0 / 3.0 - p.masspole * (costheta * costheta) / total_mass)
    )
    xacc = temp - polemass_length * thetaacc * costheta / total_mass
    tau = p.tau
    if p.kinematics_integrator == "euler":
        x = x + tau * x_dot
        x_dot = x_dot + tau * xacc
        theta = theta + tau * theta_dot
        theta_dot = theta_dot + tau * thetaacc
    else:  # semi-implicit Euler: velocities first
        x_dot = x_dot + tau * xacc
        x = x + tau * x_dot
        theta_dot = theta_dot + tau * thetaacc
        theta = theta + tau * theta_dot
    return x, x_dot, theta, theta_dot


def cartpole_terminated(state, p):
    """Whether the cart left ±x_threshold or the pole passed ±theta_threshold_radians."""
    x, _, theta, _ = state
    return (
        (x < -p.x_threshold)
        | (x > p.x_threshold)
        | (theta < -p.theta_threshold_radians)
        | (theta > p.theta_threshold_radians)
    )


# --- Acrobot (Sutton 1996; Sutton & Barto's book dynamics) ----------------------------------------


def acrobot_derivs(y, p, xp):
    """Time derivative of (theta1, theta2, dtheta1, dtheta2, torque) with the book's equations."""
    theta1, theta2, dtheta1, dtheta2, torque = y
    m1, m2, l1 = p.link_mass_1, p.link_mass_2, p.link_length_1
    lc1, lc2, i1, i2, g = p.link_com_pos_1, p.link_com_pos_2, p.link_moi, p.link_moi, p.gravity
    d1 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * xp.cos(theta2)) + i1 + i2
    d2 = m2 * (lc2**2 + l1 * lc2 * xp.cos(theta2)) + i2
    phi2 = m2 * lc2 * g * xp.cos(theta1 + theta2 - math.pi / 2.0)
    phi1 = (
        -m2 * l1 * lc2 * dtheta2**2 * xp.sin(theta2)
        - 2 * m2 * l1 * lc2 * dtheta2 * dtheta1 * xp.sin(theta2)
        + (m1 * lc1 + m2 * l1) * g * xp.cos(theta1 - math.pi / 2)
        + phi2
    )
    ddtheta2 = (torque + d2 / d1 * phi1 - m2 * l1 * lc2 * dtheta1**2 * xp.sin(theta2) - phi2) / (
        m2 * lc2**2 + i2 - d2**2 / d1
    )
    ddtheta1 = -(d2 * ddtheta2 + phi1) / d1
    return dtheta1, dtheta2, ddtheta1, ddtheta2, 0.0


def acrobot_step(state, torque, p, xp):
    """Next (theta1, theta2, dtheta1, dtheta2): one RK4 step of `p.dt`, angles wrapped, speeds bounded."""
    y = (*state, torque)
    theta1, theta2, dtheta1, dtheta2, _ = rk4(lambda s: acrobot_derivs(s, p, xp), y, p.dt)
    return (
        wrap(theta1, -math.pi, math.pi, xp),
        wrap(theta2, -math.pi, math.pi, xp),
        bound(dtheta1, -p.max_vel_1, p.max_vel_1, xp),
        bound(dtheta2, -p.max_vel_2, p.max_vel_2, xp),
    )


def acrobot_terminated(state, xp):
    """Whether the free end is above the goal line: -cos(theta1) - cos(theta2 + theta1) > 1."""
    theta1, theta2, _, _ = state
    return -xp.cos(theta1) - xp.cos(theta2 + theta1) > 1.0


def acrobot_observation(state, xp):
    """(cos theta1, sin theta1, cos theta2, sin theta2, dtheta1, dtheta2)."""
    theta1, theta2, dtheta1, dtheta2 = state
    return xp.cos(theta1), xp.sin(theta1), xp.cos(theta2), xp.sin(theta2), dtheta1, dtheta2
