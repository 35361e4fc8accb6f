"""The envs' parameters as plain frozen dataclasses, without JAX: the Gymnasium classes use them as they
are, and the JAX envs register them as pytrees (fields marked static are compile-time constants).
"""

from __future__ import annotations

import dataclasses
import math


class _Params:
    """`replace(**fields)`, as flax's struct dataclasses have it."""

    def replace(self, **changes):
        return dataclasses.replace(self, **changes)


def _static(default):
    """A field that is a compile-time constant of the JAX envs (a pytree meta field)."""
    return dataclasses.field(default=default, metadata={"static": True})


@dataclasses.dataclass(frozen=True)
class CartPoleParams(_Params):
    """Physical constants (Gymnasium's defaults) and the time limit of CartPole."""

    gravity: float = 9.8
    masscart: float = 1.0
    masspole: float = 0.1
    length: float = 0.5  # half the pole's length
    force_mag: float = 10.0
    tau: float = 0.02  # seconds per step
    theta_threshold_radians: float = 12 * 2 * math.pi / 360
    x_threshold: float = 2.4
    max_steps_in_episode: int = 200
    kinematics_integrator: str = _static("euler")  # or "semi-implicit"
    reset_bound: float = 0.05  # initial state ~ U(-reset_bound, reset_bound)^4


@dataclasses.dataclass(frozen=True)
class AcrobotParams(_Params):
    """Physical constants (Gymnasium's defaults), torque noise and the time limit of Acrobot."""

    dt: float = 0.2
    link_length_1: float = 1.0
    link_length_2: float = 1.0
    link_mass_1: float = 1.0
    link_mass_2: float = 1.0
    link_com_pos_1: float = 0.5
    link_com_pos_2: float = 0.5
    link_moi: float = 1.0
    gravity: float = 9.8
    max_vel_1: float = 4 * math.pi
    max_vel_2: float = 9 * math.pi
    max_steps_in_episode: int = 500
    # Torque noise ~ U(-max, max) added to the action's torque; static: 0 compiles without the draw.
    torque_noise_max: float = _static(0.0)
    reset_bound: float = 0.1  # initial state ~ U(-reset_bound, reset_bound)^4, rounded to float32
