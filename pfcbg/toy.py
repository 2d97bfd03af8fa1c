"""A tabular toy problem with the paper's dilemma, for tests and benchmarks.

The target (a door or window outline) is a box of fixed size in a 640 x 480
image; the vehicle's sideways and vertical steps shift it by ``step_px`` (plus a
seeded jitter) in the image, the opposite way (LEFT moves the vehicle left, so the
target moves right in the image). The discrete state and the rewards are the
project's real ones (``pfcbg.states`` classifiers, ``pfcbg.rewards``). A step
(32 px: the spec's 0.2 m at 3.5 m with a 60 deg, 640 px camera) is smaller than
the goal region (2 tau I_w = 76.8 px), so one step often leaves the discrete state
unchanged: only the continuous reward tells a good step from a bad one.

Outcomes: ``success`` (goal state reached; the only terminal transition),
``lost`` (the target's centre drifted more than ``lost_offset_px`` from the image
centre, far out of view), ``timeout`` (``max_decisions`` used up). Out of view
(but not lost) is the search state s13 with its C1 reward, as in the paper.
``lost`` and ``timeout`` end the episode without being terminal for the learner
(``done=False``): see docs/learners.md for why a terminal failure would be
rewarded by delta_p when V(s) < 0.
"""

import random
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

from pfcbg.actions import Action
from pfcbg.errors import LearnerConfigError
from pfcbg.learner import Learner, Transition
from pfcbg.measures import BoundingBox, ImageMeasures
from pfcbg.rewards import Reward, RewardConfig, task_reward
from pfcbg.states import (
    DoorState,
    Task,
    WindowState,
    allowed_actions,
    classify_door,
    classify_window,
    correct_actions,
)

# how an episode ended (module doc)
Outcome = Literal["success", "lost", "timeout"]
# the toy's states: the door's or the window's, one task per toy
ToyState = WindowState | DoorState

_SHIFT_PX = {  # image shift (x right, y down) of the target per unit step of each action
    Action.LEFT: (1.0, 0.0),
    Action.RIGHT: (-1.0, 0.0),
    Action.UP: (0.0, 1.0),
    Action.DOWN: (0.0, -1.0),
}


@dataclass(frozen=True, slots=True)
class ToyConfig:
    task: Task = Task.DOOR  # DOOR: 1-D (x offset only); WINDOW: 2-D
    image_w_px: int = 640
    image_h_px: int = 480
    box_w_px: float = 240.0
    box_h_px: float = 200.0
    step_px: float = 32.0
    step_jitter_px: float = 8.0  # each step is step_px + uniform(-jitter, +jitter)
    start_offset_max_px: float = 400.0  # start |x offset| (and |y offset| for WINDOW) below this
    max_decisions: int = 60
    lost_offset_px: float = 640.0  # |x| or |y| offset of the target centre beyond this: lost
    reward: RewardConfig = field(default_factory=RewardConfig)

    def __post_init__(self) -> None:
        if self.task is Task.OBSTACLE:
            raise LearnerConfigError("the toy problem models the window and door tasks only")
        if not 0.0 < self.step_px < 2 * self.reward.tau * self.image_w_px:
            raise LearnerConfigError("step_px must be positive and smaller than the goal region")
        if not 0.0 <= self.step_jitter_px < self.step_px:
            raise LearnerConfigError("step_jitter_px must be in [0, step_px)")
        if self.max_decisions < 1:
            raise LearnerConfigError("max_decisions must be at least 1")


@dataclass(frozen=True, slots=True)
class Observation:
    state: ToyState
    measures: ImageMeasures
    reward: Reward


class BoxToy:
    def __init__(self, config: ToyConfig, seed: int) -> None:
        self.config = config
        self.rng = random.Random(seed)
        self.offset_px = (0.0, 0.0)  # target centre minus image centre (x right, y down)
        self.decisions = 0

    def _observe(self) -> Observation:
        c = self.config
        cx = c.image_w_px / 2 + self.offset_px[0]
        cy = c.image_h_px / 2 + self.offset_px[1]
        x0, x1 = cx - c.box_w_px / 2, cx + c.box_w_px / 2
        y0, y1 = cy - c.box_h_px / 2, cy + c.box_h_px / 2
        bbox = None
        if x1 > 0 and x0 < c.image_w_px and y1 > 0 and y0 < c.image_h_px:
            bbox = BoundingBox(
                max(x0, 0.0), max(y0, 0.0), min(x1, c.image_w_px), min(y1, c.image_h_px)
            )
        m = ImageMeasures(c.image_w_px, c.image_h_px, bbox)
        tau = c.reward.tau
        s: ToyState = classify_door(m, tau) if c.task is Task.DOOR else classify_window(m, tau)
        return Observation(s, m, task_reward(c.task, m, c.reward, s))

    def reset(self) -> Observation:
        c = self.config
        lim = c.start_offset_max_px
        goal_px = c.reward.tau * c.image_w_px
        while True:  # start off the goal
            x = self.rng.uniform(-lim, lim)
            y = self.rng.uniform(-lim, lim) * c.image_h_px / c.image_w_px
            self.offset_px = (x, 0.0 if c.task is Task.DOOR else y)
            obs = self._observe()
            if abs(x) > goal_px and obs.measures.found:
                break
        self.decisions = 0
        return obs

    def step(self, action: Action) -> tuple[Observation, Outcome | None]:
        """Move; return the observation and the outcome (None while the episode goes on)."""
        c = self.config
        d = c.step_px + self.rng.uniform(-c.step_jitter_px, c.step_jitter_px)
        sx, sy = _SHIFT_PX[action]
        self.offset_px = (self.offset_px[0] + sx * d, self.offset_px[1] + sy * d)
        self.decisions += 1
        obs = self._observe()
        if max(abs(self.offset_px[0]), abs(self.offset_px[1])) > c.lost_offset_px:
            return obs, "lost"
        if obs.state.name == "S0":
            return obs, "success"
        if self.decisions >= c.max_decisions:
            return obs, "timeout"
        return obs, None


@dataclass
class TrainingRecord:
    """What a training run did, per state and per episode."""

    outcomes: list[Outcome] = field(default_factory=list)
    decisions: list[int] = field(default_factory=list)
    visits: dict[ToyState, int] = field(default_factory=dict)  # decisions taken per state
    # per state: 1-based visit index after which the greedy set was last NOT all correct
    last_wrong_visit: dict[ToyState, int] = field(default_factory=dict)
    wrong_choices: dict[ToyState, int] = field(default_factory=dict)  # incorrect actions taken
    actions: list[Action] = field(default_factory=list)

    def visits_to_learn(self, state: ToyState) -> int | None:
        """Visits after which the greedy action was correct and stayed so (None: never)."""
        n = self.visits.get(state, 0)
        last = self.last_wrong_visit.get(state, 0)
        return None if n == 0 or last == n else last + 1


def run_episode(
    learner: Learner[object],
    toy: BoxToy,
    record: TrainingRecord | None = None,
    after_learn: Callable[[ToyState, ImageMeasures], None] | None = None,
) -> Outcome:
    """One episode of ``learner`` on ``toy``; returns the outcome."""
    task = toy.config.task
    obs = toy.reset()
    learner.reset_episode(obs.reward)
    outcome: Outcome | None = None
    while outcome is None:
        s, m = obs.state, obs.measures
        a = learner.choose(s, allowed_actions(task, s), measures=m)
        obs, outcome = toy.step(a)
        done = outcome == "success"
        learner.learn(Transition(s, a, obs.reward, obs.state, done=done))
        if record is not None:
            record.actions.append(a)
            k = record.visits[s] = record.visits.get(s, 0) + 1
            good = correct_actions(task, s, m)
            if good:
                if a not in good:
                    record.wrong_choices[s] = record.wrong_choices.get(s, 0) + 1
                best = learner.best_actions(s, allowed_actions(task, s), measures=m)
                if not best <= good:
                    record.last_wrong_visit[s] = k
        if after_learn is not None:
            after_learn(s, m)
    if record is not None:
        record.outcomes.append(outcome)
        record.decisions.append(toy.decisions)
    return outcome


def train(learner: Learner[object], toy: BoxToy, episodes: int) -> TrainingRecord:
    record = TrainingRecord()
    for _ in range(episodes):
        run_episode(learner, toy, record)
    return record
