"""The reward functions of the three tasks (paper Eqs. 5 and 11-15; spec: tasks.md).

Every observation yields a :class:`Reward` holding both signals a learner may
learn from: the basic reward ``R_b`` of the state's category alone, and the
continuous reward ``r = R_b + alpha * Eva / (I_w + I_h)`` (Eqs. 11-14) or
``r = max(G_l, G_r)`` (Eq. 15, obstacle). A learner's config picks which one
it uses (:class:`RewardSignal`), so the mission loop computes one Reward per
observation and hands it to whichever learner flies.
"""

import math
from dataclasses import dataclass
from enum import Enum

from pfcbg.errors import LearnerConfigError, MeasureError, RewardError
from pfcbg.measures import ImageMeasures, ObstacleMeasures
from pfcbg.states import (
    DOOR_CATEGORY,
    TAU,
    WINDOW_CATEGORY,
    Category,
    DoorState,
    ObstacleState,
    Task,
    TaskState,
    WindowState,
    classify_door,
    classify_obstacle,
    classify_window,
)

# Rewards beyond this magnitude are refused: differences and discounted sums
# of them must stay far from float overflow (the tables stay finite).
MAX_ABS_REWARD = 1e9


class RewardSignal(Enum):
    """Which reward a learner learns from."""

    BASIC = "basic"  # R_b(category) only: the discrete reward of the traditional algorithms
    CONTINUOUS = "continuous"  # r of Eqs. 11-15: varies within one discrete state


def check_reward(value: float, what: str = "reward") -> float:
    """Return ``value`` as a float, refusing NaN, infinities and |value| > MAX_ABS_REWARD."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise RewardError(f"{what} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise RewardError(f"{what} must be finite, got {v}")
    if abs(v) > MAX_ABS_REWARD:
        raise RewardError(f"{what} magnitude must be at most {MAX_ABS_REWARD:g}, got {v}")
    return v


@dataclass(frozen=True, slots=True)
class Reward:
    """The two reward signals of one observation (dimensionless, the paper's units)."""

    basic: float  # R_b of the observed state's category
    continuous: float  # r(t) of Eqs. 11-15

    def __post_init__(self) -> None:
        object.__setattr__(self, "basic", check_reward(self.basic, "basic reward"))
        object.__setattr__(self, "continuous", check_reward(self.continuous, "continuous reward"))

    def signal(self, which: RewardSignal) -> float:
        return self.basic if which is RewardSignal.BASIC else self.continuous


@dataclass(frozen=True, slots=True)
class RewardConfig:
    """Reward parameters; the defaults are the spec's (tasks.md) and the paper's."""

    rb_c1: float = -1000.0  # R_b(C1): target not found
    rb_c2: float = -600.0  # R_b(C2): target cut by the image border
    rb_c3: float = -300.0  # R_b(C3): target whole in view, off centre
    rb_c4: float = 1000.0  # R_b(C4): goal
    alpha: float = 100.0  # scale of Eva (Eqs. 11, 13)
    eva_goal: float = 1000.0  # Eva in C4 (Eqs. 12, 14)
    image_w_px: int = 640  # I_w; measures of another image size are refused
    image_h_px: int = 480  # I_h
    tau: float = TAU  # goal tolerance on e_x, e_y when the state is classified here
    # The obstacle task has no R_b in the paper (Eq. 15 is r = max(G_l, G_r)). Its basic
    # reward, for the baselines that learn from R_b alone, is our choice: an obstacle in
    # the corridor scores like C3 (whole in view, not the goal), a clear corridor like C4.
    rb_obstacle_blocked: float = -300.0
    rb_obstacle_clear: float = 1000.0

    def __post_init__(self) -> None:
        for name in (
            "rb_c1",
            "rb_c2",
            "rb_c3",
            "rb_c4",
            "alpha",
            "eva_goal",
            "tau",
            "rb_obstacle_blocked",
            "rb_obstacle_clear",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise LearnerConfigError(f"RewardConfig.{name} must be a finite number, got {v!r}")
        for name in ("image_w_px", "image_h_px"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
                raise LearnerConfigError(f"RewardConfig.{name} must be a positive int, got {v!r}")
        if not 0.0 < self.tau < 0.5:
            raise LearnerConfigError(f"RewardConfig.tau must be in (0, 0.5), got {self.tau}")

    def rb(self, category: Category) -> float:
        return {
            Category.C1: self.rb_c1,
            Category.C2: self.rb_c2,
            Category.C3: self.rb_c3,
            Category.C4: self.rb_c4,
        }[category]


DEFAULT_REWARD_CONFIG = RewardConfig()


def _check_size(m: ImageMeasures, cfg: RewardConfig) -> None:
    if (m.image_w_px, m.image_h_px) != (cfg.image_w_px, cfg.image_h_px):
        raise MeasureError(
            f"measures are of a {m.image_w_px}x{m.image_h_px} image but the reward is "
            f"configured for {cfg.image_w_px}x{cfg.image_h_px}"
        )


def _category_reward(
    m: ImageMeasures, category: Category, eva_c3: float, cfg: RewardConfig
) -> Reward:
    if category is Category.C1:
        eva = 0.0
    elif category is Category.C2:
        eva = m.w_px + m.h_px  # visible size of the target
    elif category is Category.C3:
        eva = eva_c3
    else:
        eva = cfg.eva_goal
    rb = cfg.rb(category)
    return Reward(basic=rb, continuous=rb + cfg.alpha * eva / (cfg.image_w_px + cfg.image_h_px))


def window_reward(
    m: ImageMeasures,
    config: RewardConfig = DEFAULT_REWARD_CONFIG,
    state: WindowState | None = None,
) -> Reward:
    """Eqs. 11-12. ``state`` defaults to ``classify_window(m, config.tau)``.

    Note: the paper says r >= R_b "in the same state", which Eq. 12 contradicts
    for C3 (Eva <= 0 there); the equations, which the spec repeats, stand.
    """
    _check_size(m, config)
    if state is None:
        state = classify_window(m, config.tau)
    category = WINDOW_CATEGORY[state]
    eva_c3 = 0.0
    if category is Category.C3:
        eva_c3 = -(abs(m.g_up_px - m.g_down_px) + abs(m.g_left_px - m.g_right_px))
    return _category_reward(m, category, eva_c3, config)


def door_reward(
    m: ImageMeasures,
    config: RewardConfig = DEFAULT_REWARD_CONFIG,
    state: DoorState | None = None,
) -> Reward:
    """Eqs. 13-14. ``state`` defaults to ``classify_door(m, config.tau)``."""
    _check_size(m, config)
    if state is None:
        state = classify_door(m, config.tau)
    category = DOOR_CATEGORY[state]
    eva_c3 = 0.0
    if category is Category.C3:
        eva_c3 = -abs(m.g_left_px - m.g_right_px)
    return _category_reward(m, category, eva_c3, config)


def obstacle_reward(
    m: ObstacleMeasures,
    config: RewardConfig = DEFAULT_REWARD_CONFIG,
    state: ObstacleState | None = None,
) -> Reward:
    """Eq. 15: r = max(G_l, G_r), in pixels.

    With no obstacle detected at all, G_l and G_r are undefined; we take r = I_w,
    the value of an obstacle squeezed against an image border (our choice).
    """
    _check_size(m.image, config)
    if state is None:
        state = classify_obstacle(m)
    basic = config.rb_obstacle_clear if state is ObstacleState.CLEAR else config.rb_obstacle_blocked
    if m.image.bbox is None:
        continuous = float(config.image_w_px)
    else:
        continuous = max(m.image.g_left_px, m.image.g_right_px)
    return Reward(basic=basic, continuous=continuous)


def classify(task: Task, measures: ImageMeasures | ObstacleMeasures, tau: float = TAU) -> TaskState:
    """The task's discrete state of ``measures`` (ObstacleMeasures for the obstacle task)."""
    if task is Task.OBSTACLE:
        if not isinstance(measures, ObstacleMeasures):
            raise MeasureError("the obstacle task needs ObstacleMeasures")
        return classify_obstacle(measures)
    if not isinstance(measures, ImageMeasures):
        raise MeasureError(f"the {task.value} task needs ImageMeasures")
    return classify_window(measures, tau) if task is Task.WINDOW else classify_door(measures, tau)


def task_reward(
    task: Task,
    measures: ImageMeasures | ObstacleMeasures,
    config: RewardConfig = DEFAULT_REWARD_CONFIG,
    state: TaskState | None = None,
) -> Reward:
    """The reward of one observation of ``task`` (dispatch to the three functions above).

    ``state``, when given, must be one of ``task``'s states: the window's and the door's
    are IntEnums, so a door state would otherwise pass for the window state of its number.
    """
    if task is Task.OBSTACLE:
        if not isinstance(measures, ObstacleMeasures):
            raise MeasureError("the obstacle task needs ObstacleMeasures")
        if state is None or isinstance(state, ObstacleState):
            return obstacle_reward(measures, config, state)
    elif not isinstance(measures, ImageMeasures):
        raise MeasureError(f"the {task.value} task needs ImageMeasures")
    elif task is Task.WINDOW:
        if state is None or isinstance(state, WindowState):
            return window_reward(measures, config, state)
    elif state is None or isinstance(state, DoorState):
        return door_reward(measures, config, state)
    raise MeasureError(f"{state!r} is not a state of the {task.value} task")
