"""One decision episode, the same code on every platform (in-process or over MAVSDK).

    take off -> frame -> vision -> state, measures -> reward -> learner.reset_episode(r0)
    loop: learner.choose -> platform.act -> frame -> vision -> reward -> learner.learn
    until the goal state (then one straight move forward: success unless it crashed),
    a crash, the decision budget (timeout) or leaving the bounds (lost).

The learner rules of docs/learners.md hold: ``reset_episode(first_reward)`` before the
first ``learn``; ``done=True`` only for a transition into the goal. A crash or a loss
ends the episode without a last transition (there is no next observation to learn
from); a timeout's last transition was learned as usual with ``done=False``.
The learner belongs to the caller and persists across episodes.
"""

import asyncio
import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

from mission.errors import MissionConfigError
from mission.manoeuvres import check_altitude
from mission.platform import FlightStatus, Frames, Platform
from mission.vision.config import DoorConfig, ObstacleConfig, StereoCalibration, WindowConfig
from mission.vision.door import DEFAULT_DOOR_CONFIG, recognise_door
from mission.vision.obstacle import DEFAULT_OBSTACLE_CONFIG, recognise_obstacle
from mission.vision.result import VisionResult
from mission.vision.window import DEFAULT_WINDOW_CONFIG, recognise_window
from pfcbg.actions import Action
from pfcbg.learner import Learner, Transition
from pfcbg.rewards import DEFAULT_REWARD_CONFIG, Reward, RewardConfig, task_reward
from pfcbg.states import Task, TaskState, allowed_actions, is_goal

# Straight move through (or past) the target, from the decision point: the wall's near
# face is 3.5 m ahead and 0.2 m thick, the pole's 4 m ahead and 0.6 m deep; the vehicle's
# box reaches 0.5 m ahead of its centre (spec: tasks.md, "Default scenes").
DEFAULT_FORWARD_M = {Task.WINDOW: 5.0, Task.DOOR: 5.0, Task.OBSTACLE: 6.0}


class Outcome(Enum):
    SUCCESS = "success"  # through the window or door, or past the obstacle, no crash
    CRASH = "crash"  # touched a scene surface, hit the ground, or tipped over
    TIMEOUT = "timeout"  # the decision budget was used up
    LOST = "lost"  # left the scene's bounds


@dataclass(frozen=True, slots=True)
class Decision:
    """One decision: the state seen, the action taken in it, and that observation's reward."""

    index: int  # 0, 1, ...
    state: TaskState
    action: Action
    reward: Reward  # of the observation the action was chosen in
    settled: bool  # whether the hold after the step settled before the frame
    time_s: float  # vehicle time of the frame the decision was made on


@dataclass(frozen=True, slots=True)
class EpisodeResult:
    task: Task
    learner: str
    outcome: Outcome
    decisions: int
    flight_time_s: float  # from the takeoff command to the outcome (landing not included)
    trace: tuple[Decision, ...]
    final_state: TaskState | None  # the last state seen (None if no frame was taken)
    crash_reason: str = ""

    @property
    def success(self) -> bool:
        return self.outcome is Outcome.SUCCESS


@dataclass(frozen=True, slots=True)
class EpisodeConfig:
    """What to fly: the task, where it decides, and how the frames are read."""

    task: Task
    decision_alt_m: float
    forward_m: float | None = None  # None: DEFAULT_FORWARD_M of the task
    max_decisions: int = 60  # spec: the decision budget
    reward: RewardConfig = DEFAULT_REWARD_CONFIG
    window: WindowConfig = DEFAULT_WINDOW_CONFIG
    door: DoorConfig = DEFAULT_DOOR_CONFIG
    obstacle: ObstacleConfig = DEFAULT_OBSTACLE_CONFIG

    def __post_init__(self) -> None:
        if not isinstance(self.task, Task):
            raise MissionConfigError(f"EpisodeConfig.task must be a pfcbg Task, got {self.task!r}")
        check_altitude(self.decision_alt_m, "EpisodeConfig.decision_alt_m")
        fwd = self.forward_m
        if fwd is not None and (
            isinstance(fwd, bool)
            or not isinstance(fwd, int | float)
            or not (math.isfinite(fwd) and 0.0 < fwd <= 50.0)
        ):
            raise MissionConfigError(f"EpisodeConfig.forward_m must be in (0, 50], got {fwd!r}")
        n = self.max_decisions
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 100_000:
            raise MissionConfigError(f"EpisodeConfig.max_decisions must be in [1, 1e5], got {n!r}")

    @property
    def forward_distance_m(self) -> float:
        return DEFAULT_FORWARD_M[self.task] if self.forward_m is None else float(self.forward_m)


@dataclass(frozen=True, slots=True)
class Observation:
    vision: VisionResult
    reward: Reward
    time_s: float

    @property
    def state(self) -> TaskState:
        return self.vision.state


def recognise(
    config: EpisodeConfig, frames: Frames, calibration: StereoCalibration | None
) -> VisionResult:
    """The task's vision pipeline on one observation (mission.vision, unchanged)."""
    task = config.task
    if task is Task.WINDOW:
        return recognise_window(frames.image_bgr, config.window)
    if task is Task.DOOR:
        return recognise_door(frames.image_bgr, config.door)
    if frames.right_bgr is None or calibration is None:
        raise MissionConfigError("the obstacle task needs a stereo camera and its calibration")
    return recognise_obstacle(frames.image_bgr, frames.right_bgr, calibration, config.obstacle)


async def observe(platform: Platform, config: EpisodeConfig) -> Observation:
    """One frame through the vision pipeline to a state and a reward."""
    frames = await platform.frame(stereo=config.task is Task.OBSTACLE)
    calibration = platform.stereo_calibration
    if platform.in_simulated_time:
        vision = recognise(config, frames, calibration)
    else:  # a live vehicle: keep the event loop (MAVSDK, camera) free during the OpenCV work
        vision = await asyncio.to_thread(recognise, config, frames, calibration)
    reward = task_reward(config.task, vision.measures, config.reward, state=vision.state)
    return Observation(vision, reward, frames.time_s)


DecisionCallback = Callable[[Decision, Observation], None]


async def run_episode(
    platform: Platform,
    learner: Learner[object],
    config: EpisodeConfig,
    on_decision: DecisionCallback | None = None,
) -> EpisodeResult:
    """Fly one episode of ``config.task`` with ``learner`` (which learns as it goes).

    ``on_decision(decision, next_observation)`` is called after each action's new frame.
    The vehicle is left where the outcome found it (in the air after a success, a timeout
    or a loss): landing or resetting is the caller's.
    """
    if not isinstance(learner, Learner):
        raise MissionConfigError(f"run_episode needs a pfcbg Learner, got {learner!r}")
    if not isinstance(config, EpisodeConfig):
        raise MissionConfigError("run_episode needs an EpisodeConfig")
    task = config.task
    t0_s = (await platform.status()).time_s
    trace: list[Decision] = []

    def result(
        outcome: Outcome, last: TaskState | None, status_time_s: float, reason: str = ""
    ) -> EpisodeResult:
        return EpisodeResult(
            task,
            learner.name,
            outcome,
            len(trace),
            status_time_s - t0_s,
            tuple(trace),
            last,
            reason,
        )

    def ended(status: FlightStatus, last: TaskState | None) -> EpisodeResult | None:
        """The crash or the loss that ``status`` shows, else None (flying on)."""
        if status.crashed:
            return result(Outcome.CRASH, last, status.time_s, status.crash_reason)
        if status.out_of_bounds:
            return result(Outcome.LOST, last, status.time_s)
        return None

    status = await platform.take_off(config.decision_alt_m)
    if (over := ended(status, None)) is not None:
        return over
    obs = await observe(platform, config)
    learner.reset_episode(obs.reward)
    while True:
        if is_goal(obs.state):
            status = await platform.fly_forward(config.forward_distance_m)
            over = ended(status, obs.state)
            return over if over is not None else result(Outcome.SUCCESS, obs.state, status.time_s)
        if len(trace) >= config.max_decisions:
            status = await platform.status()
            return result(Outcome.TIMEOUT, obs.state, status.time_s)
        allowed = allowed_actions(task, obs.state)
        action = learner.choose(obs.state, allowed, measures=obs.vision.measures)
        report = await platform.act(action)
        decision = Decision(len(trace), obs.state, action, obs.reward, report.settled, obs.time_s)
        trace.append(decision)
        if (over := ended(await platform.status(), obs.state)) is not None:
            return over
        nxt = await observe(platform, config)
        learner.learn(Transition(obs.state, action, nxt.reward, nxt.state, done=is_goal(nxt.state)))
        if on_decision is not None:
            on_decision(decision, nxt)
        obs = nxt
