"""What the Gymnasium classes share: action checks, reset bounds, rendering and closing."""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import error, logger


def reset_bounds(options: dict | None, low: float, high: float) -> tuple[float, float]:
    """(low, high) for the initial state: `options["low"]` / `options["high"]` where given."""
    if options is None:
        return low, high
    try:
        return float(options.get("low", low)), float(options.get("high", high))
    except (TypeError, ValueError) as e:
        raise ValueError(f"reset options low/high must be numbers, got {options!r}") from e


def action_index(action, num_actions: int) -> int:
    """`action` as a Python int, or InvalidAction unless it is an integer in [0, num_actions)."""
    if isinstance(action, (int, np.integer)) or (
        isinstance(action, np.ndarray) and action.shape == () and np.issubdtype(action.dtype, np.integer)
    ):
        index = int(action)
        if 0 <= index < num_actions:
            return index
    raise error.InvalidAction(f"{action!r} ({type(action)}) invalid: expected an int in [0, {num_actions})")


class ClassicControlEnv(gymnasium.Env):
    """Base of the Gymnasium classes: a state as a tuple of Python floats and an optional window."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}
    frame_size: tuple[int, int] = (600, 400)

    def __init__(self, render_mode: str | None = None):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            modes = self.metadata["render_modes"]
            raise ValueError(f"render_mode must be one of {modes}, got {render_mode!r}")
        self.render_mode = render_mode
        self._state: tuple[float, ...] | None = None
        self._window = None
        self.steps_beyond_terminated: int | None = None

    def _stepped_past_termination(self) -> bool:
        """Call when a step terminates: False the first time, then warns once and counts (as Gymnasium)."""
        if self.steps_beyond_terminated is None:
            self.steps_beyond_terminated = 0
            return False
        if self.steps_beyond_terminated == 0:
            logger.warn(
                "You are calling 'step()' even though this environment has already returned terminated = True. "
                "You should always call 'reset()' once you receive 'terminated = True' -- any further steps "
                "are undefined behavior."
            )
        self.steps_beyond_terminated += 1
        return True

    @property
    def state(self) -> np.ndarray | None:
        """The float64 physical state (a copy); assign to set it."""
        return None if self._state is None else np.array(self._state, dtype=np.float64)

    @state.setter
    def state(self, value) -> None:
        self._state = None if value is None else tuple(np.asarray(value, dtype=np.float64).tolist())

    def _check_step(self, action) -> int:
        """The action as an int; raises for invalid actions and for a step before reset."""
        if self._state is None:
            raise error.ResetNeeded("Call reset before using step.")
        if action.__class__ is int and 0 <= action < self.action_space.n:
            return action
        return action_index(action, int(self.action_space.n))

    def _draw(self):
        """A pygame Surface of the current state."""
        raise NotImplementedError

    def render(self):
        """A uint8 HxWx3 frame ("rgb_array"), or draw in a window ("human")."""
        if self.render_mode is None:
            env_id = self.spec.id if self.spec is not None else type(self).__name__
            logger.warn(
                "You are calling render method without specifying any render mode. "
                f'Pass one at initialization, e.g. gymnasium.make("{env_id}", render_mode="rgb_array")'
            )
            return None
        if self._state is None:
            return None
        if self._window is None:
            from gymlab.envs.rendering import Window

            self._window = Window(self.render_mode, self.frame_size, self.metadata["render_fps"])
        return self._window.show(self._draw())

    def _after_step(self):
        if self.render_mode == "human":
            self.render()

    def close(self):
        """Close the window, if any (safe to call twice)."""
        if self._window is not None:
            self._window.close()
            self._window = None
