"""What the environment observes and is rewarded with: the choices made at ``gymnasium.make``
time, the task's states as indices, and the image measures as a vector.

Observation types (``ObsType``):

- ``state``: the paper's discrete state (what its learners see), ``Discrete(n)``, the index
  into ``task_states(task)``: the window's s0..s13 are 0..13, the door's s0, s2, s4, s8,
  s11, s12, s13 are 0..6, the obstacle's LEFT, RIGHT, CLEAR 0..2;
- ``measures``: the vision's image measures, ``Box`` float32 of ``measure_names(task)``
  (pixels of the 640 x 480 image, x right, y down; e_x, e_y in image widths / heights;
  flags 0 / 1; everything 0 when the target is not found, ``found`` says which);
- ``image``: the camera frame, RGB uint8 H x W x 3 (the left image for the obstacle task);
- ``stereo``: the obstacle task's rectified pair, uint8 2 x H x W x 3 (left, right).

Rewards (``RewardType``, pfcbg.rewards): ``continuous`` r(t+1) (Eqs. 11-15, the default),
``basic`` R_b(t+1), or ``difference`` r(t+1) - r(t) of the continuous reward.
"""

from enum import Enum
from typing import Any, TypeVar

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from pfcbg.actions import Action
from pfcbg.measures import ImageMeasures, ObstacleMeasures
from pfcbg.states import DoorState, ObstacleState, Task, TaskState, WindowState
from pfcbg_gym.errors import EnvArgumentError, EnvTypeError

E = TypeVar("E", bound=Enum)


class ObsType(Enum):
    STATE = "state"
    MEASURES = "measures"
    IMAGE = "image"
    STEREO = "stereo"


class RewardType(Enum):
    CONTINUOUS = "continuous"  # r(t+1)
    BASIC = "basic"  # R_b(t+1)
    DIFFERENCE = "difference"  # r(t+1) - r(t), continuous


# The actions in the order of pfcbg.actions: the index of Discrete(4).
ACTIONS: tuple[Action, ...] = tuple(Action)

_STATES: dict[Task, tuple[TaskState, ...]] = {
    Task.WINDOW: tuple(WindowState),
    Task.DOOR: tuple(DoorState),
    Task.OBSTACLE: tuple(ObstacleState),
}

_BOX_NAMES = ("x_min_px", "y_min_px", "x_max_px", "y_max_px")
_IMAGE_MEASURE_NAMES = (
    "found",
    *_BOX_NAMES,
    "e_x",
    "e_y",
    "w_px",
    "h_px",
    "g_left_px",
    "g_right_px",
    "g_up_px",
    "g_down_px",
    "cut_left",
    "cut_top",
    "cut_right",
    "cut_bottom",
)
# the obstacle's blob depth and the corridor the vehicle's width sweeps at that depth
_OBSTACLE_EXTRA_NAMES = ("depth_m", "corridor_x_min_px", "corridor_x_max_px")
# Their bounds in the observation space (values beyond are clipped to them): far beyond
# what the stereo pipeline measures (its nearest depth is fx B / its largest disparity,
# metres; docs/vision.md), but finite, as Gymnasium asks.
_DEPTH_MAX_M = 1000.0
_CORRIDOR_SPAN_IMAGES = 10.0  # image widths beyond either border


def parse_enum(kind: type[E], value: object, what: str) -> E:
    """``value`` as a member of ``kind`` (the member itself or its string value)."""
    if isinstance(value, kind):
        return value
    if not isinstance(value, str):
        raise EnvTypeError(f"{what} must be a string, got {value!r}")
    try:
        return kind(value)
    except ValueError:
        names = ", ".join(repr(m.value) for m in kind)
        raise EnvArgumentError(f"unknown {what} {value!r}; choose one of {names}") from None


def task_states(task: Task) -> tuple[TaskState, ...]:
    """The task's states in the order of the ``state`` observation's indices."""
    return _STATES[task]


def state_index(task: Task, state: TaskState) -> int:
    return _STATES[task].index(state)


def measure_names(task: Task) -> tuple[str, ...]:
    """The names of the ``measures`` observation's entries, in order."""
    if task is Task.OBSTACLE:
        return _IMAGE_MEASURE_NAMES + _OBSTACLE_EXTRA_NAMES
    return _IMAGE_MEASURE_NAMES


def _image_measure_bounds(w_px: float, h_px: float) -> list[tuple[float, float]]:
    return [
        (0.0, 1.0),
        (0.0, w_px),
        (0.0, h_px),
        (0.0, w_px),
        (0.0, h_px),
        (-0.5, 0.5),
        (-0.5, 0.5),
        (0.0, w_px),
        (0.0, h_px),
        (0.0, w_px),
        (0.0, w_px),
        (0.0, h_px),
        (0.0, h_px),
        (0.0, 1.0),
        (0.0, 1.0),
        (0.0, 1.0),
        (0.0, 1.0),
    ]


def measures_space(task: Task, image_w_px: int, image_h_px: int) -> spaces.Box:
    bounds = _image_measure_bounds(float(image_w_px), float(image_h_px))
    if task is Task.OBSTACLE:
        # the corridor reaches past the image borders when the pole is close
        span_px = _CORRIDOR_SPAN_IMAGES * image_w_px
        corridor_px = (-span_px, image_w_px + span_px)
        bounds += [(0.0, _DEPTH_MAX_M), corridor_px, corridor_px]
    low = np.array([lo for lo, _ in bounds], dtype=np.float32)
    high = np.array([hi for _, hi in bounds], dtype=np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def _image_values(m: ImageMeasures) -> list[float]:
    b = m.bbox
    if b is None:
        return [0.0] * len(_IMAGE_MEASURE_NAMES)
    cut = m.cut
    return [
        1.0,
        b.x_min_px,
        b.y_min_px,
        b.x_max_px,
        b.y_max_px,
        m.e_x,
        m.e_y,
        m.w_px,
        m.h_px,
        m.g_left_px,
        m.g_right_px,
        m.g_up_px,
        m.g_down_px,
        float(cut.left),
        float(cut.top),
        float(cut.right),
        float(cut.bottom),
    ]


def measure_values(measures: ImageMeasures | ObstacleMeasures) -> list[float]:
    """The measures as the ``measures`` observation lists them (``measure_names``)."""
    if isinstance(measures, ObstacleMeasures):
        extra = (measures.depth_m, measures.corridor_x_min_px, measures.corridor_x_max_px)
        return _image_values(measures.image) + [0.0 if v is None else float(v) for v in extra]
    return _image_values(measures)


def measures_vector(
    measures: ImageMeasures | ObstacleMeasures, space: spaces.Box
) -> NDArray[np.float32]:
    """The ``measures`` observation: ``measure_values`` clipped into ``space``."""
    values = np.array(measure_values(measures), dtype=np.float32)
    return np.clip(values, space.low, space.high).astype(np.float32)


def image_space(image_w_px: int, image_h_px: int, stereo: bool) -> spaces.Box:
    shape = (2, image_h_px, image_w_px, 3) if stereo else (image_h_px, image_w_px, 3)
    return spaces.Box(0, 255, shape=shape, dtype=np.uint8)


def observation_space(
    task: Task, obs_type: ObsType, image_w_px: int, image_h_px: int
) -> spaces.Space[Any]:
    """The observation space of ``obs_type`` for ``task`` (stereo only for the obstacle)."""
    if obs_type is ObsType.STATE:
        return spaces.Discrete(len(_STATES[task]))
    if obs_type is ObsType.MEASURES:
        return measures_space(task, image_w_px, image_h_px)
    if obs_type is ObsType.STEREO and task is not Task.OBSTACLE:
        raise EnvArgumentError(
            f"the stereo observation is the obstacle task's; the {task.value} task has a mono "
            "camera (use obs_type='image')"
        )
    return image_space(image_w_px, image_h_px, obs_type is ObsType.STEREO)


def action_of(value: object) -> Action:
    """The ``Action`` of a ``Discrete(4)`` action: an int (or numpy integer, or a 0-d integer
    array as a vector env passes it) in 0..3."""
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iu":
        value = value.item()
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise EnvTypeError(f"an action is an int in 0..{len(ACTIONS) - 1}, got {value!r}")
    index = int(value)
    if not 0 <= index < len(ACTIONS):
        names = ", ".join(f"{k} {a.value}" for k, a in enumerate(ACTIONS))
        raise EnvArgumentError(f"action {index} is outside Discrete({len(ACTIONS)}) ({names})")
    return ACTIONS[index]


def action_mask(allowed: tuple[Action, ...]) -> NDArray[np.int8]:
    """1 for each allowed action, in the order of ``ACTIONS`` (Gymnasium's mask dtype)."""
    return np.array([a in allowed for a in ACTIONS], dtype=np.int8)
