"""The paper's toy task (sec. toy_exper): a point in [0, 6]^2 moved by 0.1 * action, rewarded by eight Gaussian bumps.

``s' = clip(s + 0.1 * a, 0, 6)`` with ``a`` in ``[-1, 1]^2``; the reward of a step
is the bump mixture at ``s'``. The paper gives the state and action spaces, the
dynamics and the number of bumps; the layout below is ours, chosen so that the
trap the paper describes exists:

- the episode starts near the corner ``(0.5, 0.5)`` (uniform noise of +-0.1 per
  coordinate, from the seeded reset);
- the nearest bump, ``(1, 1)``, is the lowest (height 1): staying on it earns
  about 100 per episode, a local optimum that local exploration finds first;
- the highest bump (height 10) is in the far corner ``(5, 5)``, 45 steps away at
  full speed, so that walking straight there earns about 620 per 100-step
  episode (a uniformly random policy: about 25); a valley of near-zero reward separates it from the rest;
- two stepping stones of rising height (2 and 3) lie between the start and the
  goal, and three distractors (heights 4, 2.5 and 1.5) sit away from the
  straight path: the highest of them, ``(1.2, 4.6)``, is a second local optimum.

Episodes are 100 steps (a time-limit truncation, never a termination). Pixel
observations are a top-down image drawn with numpy/OpenCV (no OpenGL): the
reward map in blue (darker is higher, as in the paper's figure) and the agent as
a red dot. :func:`reward_grid` gives the map for heatmaps.

``import pixel_b2pd.envs.toy`` registers the gymnasium id ``pixel_b2pd/Toy-v0``
(``gymnasium.make("pixel_b2pd/Toy-v0", render_mode="rgb_array")``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import gymnasium
import numpy as np
from gymnasium import spaces


@dataclass(frozen=True)
class Bump:
    centre: tuple[float, float]
    height: float
    width: float   # the Gaussian's standard deviation, in state units


BUMPS = (
    Bump((1.0, 1.0), 1.0, 0.4),     # the trap: nearest to the start and lowest
    Bump((2.6, 1.4), 2.0, 0.4),     # stepping stone
    Bump((3.4, 3.0), 3.0, 0.4),     # stepping stone
    Bump((5.0, 5.0), 10.0, 0.5),    # the goal: highest, in the far corner
    Bump((1.2, 4.6), 4.0, 0.4),     # distractor: a second local optimum, off the straight path
    Bump((4.8, 1.2), 2.5, 0.4),     # distractor
    Bump((3.0, 5.3), 1.5, 0.3),     # distractor
    Bump((5.3, 3.2), 1.5, 0.3),     # distractor
)
LOW, HIGH = 0.0, 6.0
STEP_SIZE = 0.1
START = (0.5, 0.5)
START_NOISE = 0.1
EPISODE_STEPS = 100
ENV_ID = "pixel_b2pd/Toy-v0"

_CENTRES = np.array([bump.centre for bump in BUMPS])
_HEIGHTS = np.array([bump.height for bump in BUMPS])
_WIDTHS = np.array([bump.width for bump in BUMPS])
# The blue of the highest reward (matplotlib's "Blues" at 1) and the agent's red, as RGB.
_DARK_BLUE = np.array([8, 48, 107], np.float64)
_AGENT_RED = (220, 20, 20)
_SUBPIXEL_BITS = 8


GOAL, TRAP = 3, 0   # indices into BUMPS


def _squared_distances(points: np.ndarray) -> np.ndarray:
    """|point - c_k|^2 to every bump's centre, shape (..., len(BUMPS))."""
    return ((np.asarray(points, np.float64)[..., None, :] - _CENTRES) ** 2).sum(-1)


def bump_at(points: np.ndarray) -> np.ndarray:
    """The index into BUMPS of the bump within two widths of each point, -1 where there is none."""
    inside = np.sqrt(_squared_distances(points)) <= 2.0 * _WIDTHS
    return np.where(inside.any(-1), np.argmax(inside, axis=-1), -1)


def reward_at(points: np.ndarray) -> np.ndarray:
    """The reward at ``points`` (shape ``(..., 2)``): ``sum_k h_k exp(-|s - c_k|^2 / (2 w_k^2))``."""
    squared = _squared_distances(points)
    return (_HEIGHTS * np.exp(-squared / (2.0 * _WIDTHS ** 2))).sum(-1)


def reward_grid(resolution: int = 200) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``xs``, ``ys`` and ``reward`` with ``reward[i, j]`` the reward at ``(xs[j], ys[i])``, over [0, 6]^2.

    For heatmaps: ``plt.imshow(reward, origin="lower", extent=(0, 6, 0, 6))``.
    """
    xs = ys = np.linspace(LOW, HIGH, resolution)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1)
    return xs, ys, reward_at(grid)


def _pixel_centres(size: int) -> np.ndarray:
    """The state at each pixel's centre, ``(size, size, 2)``, with row 0 at the top (y = 6)."""
    coords = (np.arange(size) + 0.5) * (HIGH - LOW) / size + LOW
    xs, ys = np.meshgrid(coords, coords[::-1])
    return np.stack([xs, ys], axis=-1)


class ToyEnv(gymnasium.Env):
    """The toy task as a gymnasium environment; observations are the position ``(x, y)``, float32.

    ``render()`` draws the top-down image at ``render_size``; pixel_b2pd's
    ``obs=pixels`` uses it as the observation.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, render_mode: str | None = None, render_size: int = 84):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"ToyEnv renders only render_mode='rgb_array', not {render_mode!r}.")
        self.render_mode = render_mode
        self.render_size = render_size
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.observation_space = spaces.Box(LOW, HIGH, (2,), np.float32)
        self.position = np.array(START, np.float64)
        self._backgrounds: dict[int, np.ndarray] = {}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.position = np.array(START) + self.np_random.uniform(-START_NOISE, START_NOISE, 2)
        return self.position.astype(np.float32), {}

    def step(self, action: np.ndarray):
        action = np.clip(np.asarray(action, np.float64), -1.0, 1.0)
        self.position = np.clip(self.position + STEP_SIZE * action, LOW, HIGH)
        return self.position.astype(np.float32), float(reward_at(self.position)), False, False, {}

    def render(self) -> np.ndarray:
        return self.draw(self.render_size)

    def draw(self, size: int) -> np.ndarray:
        """An ``(size, size, 3)`` uint8 top-down image: the reward map and the agent as a red dot."""
        frame = self._background(size).copy()
        scale = size / (HIGH - LOW) * (1 << _SUBPIXEL_BITS)
        # Sub-pixel, anti-aliased drawing: a move smaller than a pixel still changes the image.
        centre = (int(round((self.position[0] - LOW) * scale - 0.5 * (1 << _SUBPIXEL_BITS))),
                  int(round((HIGH - self.position[1]) * scale - 0.5 * (1 << _SUBPIXEL_BITS))))
        radius = int(round(max(size / 40.0, 1.0) * (1 << _SUBPIXEL_BITS)))
        cv2.circle(frame, centre, radius, _AGENT_RED, thickness=-1, lineType=cv2.LINE_AA, shift=_SUBPIXEL_BITS)
        return frame

    def _background(self, size: int) -> np.ndarray:
        if size not in self._backgrounds:
            # sqrt so that the low bumps stay visible next to the goal's height of 10.
            shade = np.sqrt(reward_at(_pixel_centres(size)) / _HEIGHTS.max()).clip(0.0, 1.0)[..., None]
            image = 255.0 * (1.0 - shade) + _DARK_BLUE * shade
            self._backgrounds[size] = image.round().astype(np.uint8)
        return self._backgrounds[size]


if ENV_ID not in gymnasium.registry:
    # gymnasium's EnvCreator type wants a bare **kwargs constructor
    gymnasium.register(ENV_ID, entry_point=ToyEnv, max_episode_steps=EPISODE_STEPS)  # type: ignore[arg-type]
