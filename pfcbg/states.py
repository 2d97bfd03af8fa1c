"""The per-task state recognition contract (spec: tasks.md).

Pure functions from image measures to the paper's discrete states, their
reward categories, the actions allowed in them, and the correct actions that
the hand-coded oracle takes and the benchmarks score against.
"""

from enum import Enum, IntEnum

from pfcbg.actions import Action
from pfcbg.measures import ImageMeasures, ObstacleMeasures

TAU = 0.06  # goal tolerance on e_x, e_y (spec default)


class Task(Enum):
    WINDOW = "window"
    DOOR = "door"
    OBSTACLE = "obstacle"


class Category(Enum):
    """Reward categories of the window and door tasks (paper: C1..C4)."""

    C1 = 1  # target not found
    C2 = 2  # target cut by the image border
    C3 = 3  # target whole in view, off centre
    C4 = 4  # goal


class WindowState(IntEnum):
    S0 = 0
    S1 = 1
    S2 = 2
    S3 = 3
    S4 = 4
    S5 = 5
    S6 = 6
    S7 = 7
    S8 = 8
    S9 = 9
    S10 = 10
    S11 = 11
    S12 = 12
    S13 = 13


class DoorState(IntEnum):
    S0 = 0
    S2 = 2
    S4 = 4
    S8 = 8
    S11 = 11
    S12 = 12
    S13 = 13


class ObstacleState(Enum):
    LEFT = "left"  # obstacle centre left of the image centre
    RIGHT = "right"  # obstacle centre right of, or at, the image centre
    CLEAR = "clear"  # nothing in the flight corridor: the goal


TaskState = WindowState | DoorState | ObstacleState


class DoorSplitS8(Enum):
    """The door's s8 split by the cut side: what a learner sees in the "door-split" variant.

    The spec's s8 is "cut at the top or the bottom" with UP correct when the top is cut and
    DOWN otherwise (``correct_actions``): one state, two correct actions, which a learner
    with one preference per state cannot tell apart. The split keys make the cut side part
    of the state; ``DoorState`` itself stays the spec's.
    """

    S8_TOP = "s8-top"  # the top cut: UP
    S8_BOTTOM = "s8-bottom"  # the bottom cut: DOWN (top and bottom both cut cancel: not s8)


# what a learner may be given as its state: a task state, or a door-split key
LearnerState = TaskState | DoorSplitS8

L, U, R, D = Action.LEFT, Action.UP, Action.RIGHT, Action.DOWN

# (left, top, right, bottom) cut pattern -> window state (after opposite sides cancel)
_WINDOW_CUTS = {
    (True, False, False, False): WindowState.S2,
    (True, True, False, False): WindowState.S3,
    (False, True, False, False): WindowState.S4,
    (False, True, True, False): WindowState.S5,
    (False, False, True, False): WindowState.S6,
    (False, False, True, True): WindowState.S7,
    (False, False, False, True): WindowState.S8,
    (True, False, False, True): WindowState.S9,
}

WINDOW_CATEGORY = {
    WindowState.S13: Category.C1,
    **{s: Category.C2 for s in _WINDOW_CUTS.values()},
    WindowState.S1: Category.C3,
    WindowState.S10: Category.C3,
    WindowState.S11: Category.C3,
    WindowState.S12: Category.C3,
    WindowState.S0: Category.C4,
}

DOOR_CATEGORY = {
    DoorState.S13: Category.C1,
    DoorState.S2: Category.C2,
    DoorState.S4: Category.C2,
    DoorState.S8: Category.C2,
    DoorState.S11: Category.C3,
    DoorState.S12: Category.C3,
    DoorState.S0: Category.C4,
}

WINDOW_CORRECT = {
    WindowState.S2: frozenset({L}),
    WindowState.S3: frozenset({L, U}),
    WindowState.S4: frozenset({U}),
    WindowState.S5: frozenset({U, R}),
    WindowState.S6: frozenset({R}),
    WindowState.S7: frozenset({R, D}),
    WindowState.S8: frozenset({D}),
    WindowState.S9: frozenset({D, L}),
    WindowState.S1: frozenset({L}),
    WindowState.S10: frozenset({R}),
    WindowState.S11: frozenset({U}),
    WindowState.S12: frozenset({D}),
}


def classify_window(m: ImageMeasures, tau: float = TAU) -> WindowState:
    if not m.found:
        return WindowState.S13
    cut = m.cut
    if cut.any:
        return _WINDOW_CUTS[(cut.left, cut.top, cut.right, cut.bottom)]
    e_x, e_y = m.e_x, m.e_y
    if abs(e_x) <= tau and abs(e_y) <= tau:
        return WindowState.S0
    if abs(e_x) >= abs(e_y):
        return WindowState.S1 if e_x < 0 else WindowState.S10
    return WindowState.S11 if e_y < 0 else WindowState.S12


def classify_door(m: ImageMeasures, tau: float = TAU) -> DoorState:
    if not m.found:
        return DoorState.S13
    cut = m.cut
    if cut.left:
        return DoorState.S2
    if cut.right:
        return DoorState.S4
    if cut.top or cut.bottom:
        return DoorState.S8
    if abs(m.e_x) <= tau:
        return DoorState.S0
    return DoorState.S11 if m.e_x < 0 else DoorState.S12


def classify_obstacle(m: ObstacleMeasures) -> ObstacleState:
    b = m.image.bbox
    if b is None or m.corridor_x_min_px is None or m.corridor_x_max_px is None:
        return ObstacleState.CLEAR
    if b.x_max_px <= m.corridor_x_min_px or b.x_min_px >= m.corridor_x_max_px:
        return ObstacleState.CLEAR
    return ObstacleState.LEFT if m.image.e_x < 0 else ObstacleState.RIGHT


def split_door_s8(state: TaskState, m: ImageMeasures) -> LearnerState:
    """The learner's state of the door-split variant: s8 as ``DoorSplitS8`` by the cut side
    of ``m`` (the same rule as ``correct_actions``: top cut -> S8_TOP, else S8_BOTTOM);
    every other state unchanged. ``m`` is the observation's image measures."""
    if state is not DoorState.S8:
        return state
    return DoorSplitS8.S8_TOP if m.cut.top else DoorSplitS8.S8_BOTTOM


def allowed_actions(task: Task, state: LearnerState) -> tuple[Action, ...]:
    """The actions a learner may choose in ``state`` (the door allows UP, DOWN only in s8,
    and in both of its split keys)."""
    if task is Task.WINDOW:
        return (L, U, R, D)
    if task is Task.DOOR:
        return (L, R, U, D) if state is DoorState.S8 or isinstance(state, DoorSplitS8) else (L, R)
    return (L, R)


def correct_actions(task: Task, state: LearnerState, m: ImageMeasures) -> frozenset[Action]:
    """The actions the spec scores as correct; empty in search and goal states.

    The door-split keys have one each (S8_TOP: UP, S8_BOTTOM: DOWN), whatever ``m``.
    """
    if task is Task.WINDOW:
        return WINDOW_CORRECT.get(state, frozenset())  # type: ignore[arg-type]
    if task is Task.DOOR:
        if state is DoorState.S2 or state is DoorState.S11:
            return frozenset({L})
        if state is DoorState.S4 or state is DoorState.S12:
            return frozenset({R})
        if state is DoorState.S8:
            return frozenset({U}) if m.cut.top else frozenset({D})
        if state is DoorSplitS8.S8_TOP:
            return frozenset({U})
        if state is DoorSplitS8.S8_BOTTOM:
            return frozenset({D})
        return frozenset()
    if state is ObstacleState.LEFT:
        return frozenset({R})
    if state is ObstacleState.RIGHT:
        return frozenset({L})
    return frozenset()


def is_goal(state: LearnerState) -> bool:
    return state in (WindowState.S0, DoorState.S0, ObstacleState.CLEAR)
