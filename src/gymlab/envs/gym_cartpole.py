"""CartPole as a Gymnasium class: numpy/Python float64, the dynamics of `gymlab.envs.dynamics`."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from gymlab.envs import dynamics
from gymlab.envs.gym_base import ClassicControlEnv, reset_bounds
from gymlab.envs.params import CartPoleParams as EnvParams


class CartPoleEnv(ClassicControlEnv):
    """
    ## Description
    The cart-pole problem of Barto, Sutton and Anderson (1983), written for gymlab from its equations:
    a pole is attached by an un-actuated joint to a cart on a frictionless track; pushing the cart left
    or right must keep the pole upright. The same dynamics (one function, `gymlab.envs.dynamics`)
    drive the pure JAX env of `gymlab.envs.make("CartPole-v0")`.

    ## Action Space
    `Discrete(2)`: 0 pushes the cart to the left, 1 to the right, with a force of 10 N.

    ## Observation Space
    A float32 `ndarray` of shape `(4,)`:

    | Num | Observation           | Min                 | Max               |
    |-----|-----------------------|---------------------|-------------------|
    | 0   | Cart Position         | -4.8                | 4.8               |
    | 1   | Cart Velocity         | -Inf                | Inf               |
    | 2   | Pole Angle            | ~ -0.418 rad (-24°) | ~ 0.418 rad (24°) |
    | 3   | Pole Angular Velocity | -Inf                | Inf               |

    The state itself is kept in float64 (`env.unwrapped.state`).

    ## Rewards
    +1 for every step taken, the terminating step included.

    ## Starting State
    All four state variables are drawn from U(-0.05, 0.05) with `self.np_random`, exactly as
    Gymnasium's CartPole does, so the same seed gives the same episode.

    ## Episode End
    1. Termination: the pole angle leaves ±12°.
    2. Termination: the cart position leaves ±2.4.
    3. Truncation: 200 steps for `gymlab/CartPole-v0`, 500 for `gymlab/CartPole-v1` (the `TimeLimit`
       wrapper added by `gymnasium.make`).

    Stepping after termination warns once and gives reward 0, as in Gymnasium.

    ## Arguments
    ```python
    >>> import gymnasium, gymlab.envs
    >>> env = gymnasium.make("gymlab/CartPole-v0", render_mode="rgb_array")
    >>> obs, info = env.reset(seed=0, options={"low": -0.05, "high": 0.05})
    ```

    | Parameter               | Type          | Default   | Description                                          |
    |-------------------------|---------------|-----------|------------------------------------------------------|
    | `render_mode`           | `str` or `None` | `None`    | `"rgb_array"` (uint8 frames) or `"human"` (a window) |
    | `kinematics_integrator` | `str`         | `"euler"` | `"euler"` or `"semi-implicit"` (velocities first)    |

    ## Version History
    * v1: time limit 500 steps, reward threshold 475.
    * v0: time limit 200 steps, reward threshold 195.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(self, render_mode: str | None = None, kinematics_integrator: str = "euler"):
        super().__init__(render_mode)
        if kinematics_integrator not in ("euler", "semi-implicit"):
            raise ValueError(
                f"kinematics_integrator must be 'euler' or 'semi-implicit', got {kinematics_integrator!r}"
            )
        self.params = EnvParams(kinematics_integrator=kinematics_integrator)
        p = self.params
        high = np.array([p.x_threshold * 2, np.inf, p.theta_threshold_radians * 2, np.inf], dtype=np.float32)
        self.action_space = spaces.Discrete(2)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)

    def step(self, action):
        """Push the cart; returns (obs, reward, terminated, False, {})."""
        action = self._check_step(action)
        p = self.params
        state = dynamics.cartpole_step(self._state, action, p, dynamics.PY)
        self._state = state
        terminated = dynamics.cartpole_terminated(state, p)
        reward = 0.0 if terminated and self._stepped_past_termination() else 1.0
        self._after_step()
        return np.array(state, dtype=np.float32), reward, terminated, False, {}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Seed (optionally) and draw the initial state from U(low, high)^4, default ±0.05."""
        super().reset(seed=seed)
        bound = float(self.params.reset_bound)
        low, high = reset_bounds(options, -bound, bound)
        self._state = tuple(self.np_random.uniform(low=low, high=high, size=(4,)).tolist())
        self.steps_beyond_terminated = None
        self._after_step()
        return np.array(self._state, dtype=np.float32), {}

    def _draw(self):
        from gymlab.envs.rendering import draw_cartpole

        x, _, theta, _ = self._state
        return draw_cartpole(x, theta, self.params.x_threshold, self.params.length)

