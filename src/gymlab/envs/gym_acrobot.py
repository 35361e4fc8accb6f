"""Acrobot-v1 as a Gymnasium class: Python float64, the dynamics of `gymlab.envs.dynamics`."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from gymlab.envs import dynamics
from gymlab.envs.gym_base import ClassicControlEnv, reset_bounds
from gymlab.envs.params import AcrobotParams as EnvParams


class AcrobotEnv(ClassicControlEnv):
    """
    ## Description
    The acrobot of Sutton (1996) with the dynamics of Sutton and Barto's book, written for gymlab from
    its equations: two links hang from a fixed pivot and only the joint between them is actuated. The
    goal is to swing the free end above a line one link length above the pivot. One fourth-order
    Runge-Kutta step of `dt = 0.2` s per action; the same function drives the pure JAX env of
    `gymlab.envs.make("Acrobot-v1")`.

    ## Action Space
    `Discrete(3)`: the torque on the actuated joint, -1 (action 0), 0 (action 1) or +1 (action 2) N m.

    ## Observation Space
    A float32 `ndarray` of shape `(6,)`:

    | Num | Observation                  | Min                 | Max               |
    |-----|------------------------------|---------------------|-------------------|
    | 0   | Cosine of `theta1`           | -1                  | 1                 |
    | 1   | Sine of `theta1`             | -1                  | 1                 |
    | 2   | Cosine of `theta2`           | -1                  | 1                 |
    | 3   | Sine of `theta2`             | -1                  | 1                 |
    | 4   | Angular velocity of `theta1` | ~ -12.567 (-4 * pi) | ~ 12.567 (4 * pi) |
    | 5   | Angular velocity of `theta2` | ~ -28.274 (-9 * pi) | ~ 28.274 (9 * pi) |

    `theta1 = 0` is the first link hanging down; `theta2` is relative to the first link. Angles are
    wrapped to [-pi, pi] and the velocities bounded at ±4π and ±9π rad/s.

    ## Rewards
    -1 for every step that does not reach the goal, 0 on the step that does.

    ## Starting State
    The four state variables are drawn from U(-0.1, 0.1) with `self.np_random` and rounded to float32,
    exactly as Gymnasium's Acrobot does, so the same seed gives the same episode.

    ## Episode End
    1. Termination: the free end is above the goal line, `-cos(theta1) - cos(theta2 + theta1) > 1`.
    2. Truncation: 500 steps (the `TimeLimit` wrapper added by `gymnasium.make("gymlab/Acrobot-v1")`).

    Stepping after termination warns once; the dynamics and rewards go on as in Gymnasium's Acrobot.

    ## Arguments
    ```python
    >>> import gymnasium, gymlab.envs
    >>> env = gymnasium.make("gymlab/Acrobot-v1", render_mode="rgb_array", torque_noise_max=0.0)
    >>> obs, info = env.reset(seed=0, options={"low": -0.1, "high": 0.1})
    ```

    | Parameter          | Type          | Default | Description                                                 |
    |--------------------|---------------|---------|-------------------------------------------------------------|
    | `render_mode`      | `str` or `None` | `None`  | `"rgb_array"` (uint8 frames) or `"human"` (a window)        |
    | `torque_noise_max` | `float`       | `0.0`   | noise U(-max, max) drawn from `np_random` onto each torque |

    ## Version History
    * v1: observations are cos/sin of the angles; time limit 500 steps, reward threshold -100.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 15}
    frame_size = (500, 500)

    def __init__(self, render_mode: str | None = None, torque_noise_max: float = 0.0):
        super().__init__(render_mode)
        self.params = EnvParams(torque_noise_max=float(torque_noise_max))
        p = self.params
        high = np.array([1.0, 1.0, 1.0, 1.0, p.max_vel_1, p.max_vel_2], dtype=np.float32)
        self.action_space = spaces.Discrete(3)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)

    def step(self, action):
        """Apply the action's torque for one RK4 step; returns (obs, reward, terminated, False, {})."""
        action = self._check_step(action)
        p = self.params
        torque = action - 1.0
        if p.torque_noise_max > 0:
            torque += self.np_random.uniform(-p.torque_noise_max, p.torque_noise_max)
        state = dynamics.acrobot_step(self._state, torque, p, dynamics.PY)
        self._state = state
        terminated = bool(dynamics.acrobot_terminated(state, dynamics.PY))
        if terminated:
            self._stepped_past_termination()  # warns on a step after the end; rewards as Gymnasium's
        self._after_step()
        obs = np.array(dynamics.acrobot_observation(state, dynamics.PY), dtype=np.float32)
        return obs, (0.0 if terminated else -1.0), terminated, False, {}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Seed (optionally) and draw the initial state from U(low, high)^4 (default ±0.1) in float32."""
        super().reset(seed=seed)
        bound = float(self.params.reset_bound)
        low, high = reset_bounds(options, -bound, bound)
        start = self.np_random.uniform(low=low, high=high, size=(4,)).astype(np.float32)
        self._state = tuple(start.tolist())
        self.steps_beyond_terminated = None
        self._after_step()
        # Gymnasium computes the first observation from the float32 state, in float32.
        return np.array(dynamics.acrobot_observation(tuple(start), np), dtype=np.float32), {}

    def _draw(self):
        from gymlab.envs.rendering import draw_acrobot

        theta1, theta2, _, _ = self._state
        return draw_acrobot(theta1, theta2, (self.params.link_length_1, self.params.link_length_2))
