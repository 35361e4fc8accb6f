"""Pictures of CartPole and Acrobot with pygame (the optional extra `gymlab[render]`).

Drawing reads a state and never changes it. `render_frame(env_id, obs_or_state)` turns one JAX state,
one observation or one Gymnasium state into a uint8 HxWx3 frame without a window.
"""

from __future__ import annotations

import math

import numpy as np

CARTPOLE_SIZE = (600, 400)  # width, height in pixels
ACROBOT_SIZE = (500, 500)
WHITE, BLACK = (255, 255, 255), (0, 0, 0)
POLE_COLOUR, AXLE_COLOUR = (202, 152, 101), (129, 132, 203)
LINK_COLOUR, JOINT_COLOUR = (0, 204, 204), (204, 204, 0)


def import_pygame():
    """pygame and pygame.gfxdraw, or an error that names the extra to install."""
    try:
        import pygame
        from pygame import gfxdraw
    except ImportError as e:
        from gymnasium.error import DependencyNotInstalled

        raise DependencyNotInstalled(
            'rendering needs pygame, which is not installed: run `pip install "gymlab[render]"`'
        ) from e
    return pygame, gfxdraw


def _rotated_box(length, half_width, angle, origin):
    """Corners of a bar from `origin` along `angle` (radians, counter-clockwise from +x)."""
    c, s = math.cos(angle), math.sin(angle)
    corners = [(0.0, -half_width), (0.0, half_width), (length, half_width), (length, -half_width)]
    return [(origin[0] + u * c - v * s, origin[1] + u * s + v * c) for u, v in corners]


def _polygon(gfxdraw, surface, points, colour):
    gfxdraw.aapolygon(surface, points, colour)
    gfxdraw.filled_polygon(surface, points, colour)


def _disc(gfxdraw, surface, centre, radius, colour):
    x, y = int(centre[0]), int(centre[1])
    gfxdraw.aacircle(surface, x, y, int(radius), colour)
    gfxdraw.filled_circle(surface, x, y, int(radius), colour)


def draw_cartpole(x: float, theta: float, x_threshold: float = 2.4, pole_half_length: float = 0.5):
    """A pygame Surface of the track, the cart at `x`, the pole at `theta` and its axle."""
    pygame, gfxdraw = import_pygame()
    width, height = CARTPOLE_SIZE
    scale = width / (2 * x_threshold)
    surface = pygame.Surface(CARTPOLE_SIZE)
    surface.fill(WHITE)
    # Drawn with y pointing up, then flipped.
    cart_x, track_y = x * scale + width / 2.0, 100
    cart_w, cart_h, pole_w = 50.0, 30.0, 10.0
    cart = [(cart_x - cart_w / 2, track_y - cart_h / 2), (cart_x - cart_w / 2, track_y + cart_h / 2),
            (cart_x + cart_w / 2, track_y + cart_h / 2), (cart_x + cart_w / 2, track_y - cart_h / 2)]
    _polygon(gfxdraw, surface, cart, BLACK)
    axle = (cart_x, track_y + cart_h / 4)
    pole_len = scale * 2 * pole_half_length
    # theta = 0 is upright and grows clockwise; the bar starts half a width below the axle.
    angle = math.pi / 2 - theta
    start = (axle[0] - pole_w / 2 * math.cos(angle), axle[1] - pole_w / 2 * math.sin(angle))
    _polygon(gfxdraw, surface, _rotated_box(pole_len, pole_w / 2, angle, start), POLE_COLOUR)
    _disc(gfxdraw, surface, axle, pole_w / 2, AXLE_COLOUR)
    gfxdraw.hline(surface, 0, width, track_y, BLACK)
    return pygame.transform.flip(surface, False, True)


def draw_acrobot(theta1: float, theta2: float, link_lengths: tuple[float, float] = (1.0, 1.0)):
    """A pygame Surface of the goal line and the two links (theta = 0: hanging down)."""
    pygame, gfxdraw = import_pygame()
    size = ACROBOT_SIZE[0]
    reach = link_lengths[0] + link_lengths[1] + 0.2
    scale, centre = size / (2 * reach), size / 2
    surface = pygame.Surface(ACROBOT_SIZE)
    surface.fill(WHITE)
    goal_y = centre + 1.0 * scale  # the goal height is 1 above the pivot (y up, flipped below)
    pygame.draw.line(surface, BLACK, (centre - reach * scale, goal_y), (centre + reach * scale, goal_y))
    joint = (centre, centre)
    for length, angle in zip(link_lengths, (theta1, theta1 + theta2), strict=True):
        direction = angle - math.pi / 2  # angle 0 points down
        _polygon(gfxdraw, surface, _rotated_box(length * scale, 0.1 * scale, direction, joint), LINK_COLOUR)
        _disc(gfxdraw, surface, joint, 0.1 * scale, JOINT_COLOUR)
        reach_px = length * scale
        joint = (joint[0] + reach_px * math.cos(direction), joint[1] + reach_px * math.sin(direction))
    return pygame.transform.flip(surface, False, True)


def surface_to_array(surface) -> np.ndarray:
    """uint8 HxWx3 copy of a pygame Surface."""
    pygame, _ = import_pygame()
    return np.ascontiguousarray(np.transpose(pygame.surfarray.array3d(surface), (1, 0, 2)))


def _angles(env_id: str, obs_or_state) -> tuple[float, float]:
    """(x, theta) of CartPole or (theta1, theta2) of Acrobot from a state or an observation."""
    names = ("x", "theta") if env_id.startswith("CartPole") else ("theta1", "theta2")
    if all(hasattr(obs_or_state, n) for n in names):
        return tuple(float(np.asarray(getattr(obs_or_state, n))) for n in names)
    vector = np.asarray(obs_or_state, dtype=np.float64).reshape(-1)
    if env_id.startswith("CartPole"):
        return float(vector[0]), float(vector[2])
    if vector.size == 4:  # a Gymnasium state: theta1, theta2, dtheta1, dtheta2
        return float(vector[0]), float(vector[1])
    c1, s1, c2, s2 = vector[:4]  # an observation: cos/sin of both angles
    return math.atan2(s1, c1), math.atan2(s2, c2)


def render_frame(env_id: str, obs_or_state) -> np.ndarray:
    """uint8 HxWx3 picture of one state (JAX `EnvState` or Gymnasium state vector) or observation.

    CartPole: 400x600 (x and theta are entries 0 and 2 of both). Acrobot: 500x500, from an `EnvState`,
    a 4-vector (theta1, theta2, ...) or a 6-vector observation (cos/sin of the angles, ...).
    """
    if env_id not in ("CartPole-v0", "CartPole-v1", "Acrobot-v1"):
        raise ValueError(f"render_frame draws CartPole-v0, CartPole-v1 and Acrobot-v1, not {env_id!r}")
    a, b = _angles(env_id, obs_or_state)
    surface = draw_cartpole(a, b) if env_id.startswith("CartPole") else draw_acrobot(a, b)
    return surface_to_array(surface)


class Window:
    """The render target of a Gymnasium class: an off-screen surface or a paced display window."""

    def __init__(self, mode: str, size: tuple[int, int], fps: int):
        self.mode, self.size, self.fps = mode, size, fps
        self.pygame, _ = import_pygame()
        self.screen = None
        self.clock = None

    def show(self, surface):
        """Display `surface` (human) or return it as a uint8 frame (rgb_array)."""
        pygame = self.pygame
        if self.mode == "rgb_array":
            return surface_to_array(surface)
        if self.screen is None:
            pygame.display.init()
            self.screen = pygame.display.set_mode(self.size)
            self.clock = pygame.time.Clock()
        self.screen.blit(surface, (0, 0))
        pygame.event.pump()
        self.clock.tick(self.fps)
        pygame.display.flip()
        return None

    def close(self):
        """Close the window, if one was opened."""
        if self.screen is not None:
            self.pygame.display.quit()
            self.screen = None
