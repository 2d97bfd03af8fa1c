"""What the mission sees of a vehicle and its camera: one small Protocol, two implementations.

- ``mission.inprocess.InProcessPlatform``: the lockstep ``aircraft.simulator.Simulator``
  and a ``sim_camera`` renderer in simulated time, no wall-clock waits (the experiment path);
- ``mission.mavsdk_platform.MavsdkPlatform``: any PX4 vehicle over MAVSDK (the SITL or a real
  one) with frames from its camera's video stream.

The episode loop (``mission.episode``) talks to a ``Platform`` only. Times are simulated
seconds on the in-process platform and the vehicle's own clock (``time_boot_ms``) over
MAVSDK; both count from the vehicle's boot or reset, so only differences matter.
"""

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from aircraft.frames import Ned
from mission.errors import MissionConfigError
from mission.vision import StereoCalibration
from pfcbg.actions import Action


def _positive(owner: str, **values: float) -> None:
    for name, v in values.items():
        if (
            isinstance(v, bool)
            or not isinstance(v, int | float)
            or not (math.isfinite(v) and v > 0)
        ):
            raise MissionConfigError(f"{owner}.{name} must be a positive finite number, got {v!r}")


@dataclass(frozen=True, slots=True)
class StepConfig:
    """How one discrete action is flown (spec: tasks.md, "Actions"), and when it has settled.

    The step: body velocity ``speed_mps`` along the action's FRD direction for
    ``duration_s``, then a zero-velocity hold. Settled: for ``settle_dwell_s`` the
    speed stayed under ``settle_speed_mps`` and the roll and pitch rates under
    ``settle_rate_degps`` (the camera has stopped swinging), checked no sooner than
    ``settle_min_s`` after the hold began; ``settle_timeout_s`` after the hold began
    the frame is taken anyway (and the action reported as not settled). Rates, not
    angles: in a steady wind the vehicle holds its position tilted into the wind.
    """

    speed_mps: float = 0.4
    duration_s: float = 0.5
    settle_speed_mps: float = 0.05
    settle_rate_degps: float = 3.0
    settle_min_s: float = 0.3
    settle_dwell_s: float = 0.2
    settle_timeout_s: float = 6.0
    forward_speed_mps: float = 1.0  # the final straight move through (or past) the target

    def __post_init__(self) -> None:
        _positive(
            "StepConfig",
            speed_mps=self.speed_mps,
            duration_s=self.duration_s,
            settle_speed_mps=self.settle_speed_mps,
            settle_rate_degps=self.settle_rate_degps,
            settle_min_s=self.settle_min_s,
            settle_dwell_s=self.settle_dwell_s,
            settle_timeout_s=self.settle_timeout_s,
            forward_speed_mps=self.forward_speed_mps,
        )
        if self.speed_mps > 5.0 or self.forward_speed_mps > 5.0:
            raise MissionConfigError("StepConfig speeds above 5 m/s are not decision steps")
        if self.settle_timeout_s < self.settle_min_s + self.settle_dwell_s:
            raise MissionConfigError("StepConfig.settle_timeout_s is shorter than min + dwell")


DEFAULT_STEP = StepConfig()


@dataclass(frozen=True, slots=True)
class Frames:
    """One camera observation: a BGR image, or a rectified stereo pair (left = ``image_bgr``).

    ``time_s`` is when the frame was taken (the vehicle's clock; on a camera without
    stamps, the vehicle time at which the frame was received).
    """

    image_bgr: np.ndarray
    time_s: float
    right_bgr: np.ndarray | None = None

    @property
    def stereo(self) -> bool:
        return self.right_bgr is not None


@dataclass(frozen=True, slots=True)
class ActionReport:
    """How one action went: whether the hold settled, and the vehicle time it ended at."""

    action: Action
    settled: bool
    end_time_s: float


@dataclass(frozen=True, slots=True)
class FlightStatus:
    """The vehicle as the mission sees it now."""

    time_s: float
    pos_ned_m: Ned
    crashed: bool
    crash_reason: str  # "" unless crashed (e.g. the scene object hit)
    out_of_bounds: bool  # outside the scene's (or the mission's) bounds: the episode is lost


@runtime_checkable
class Platform(Protocol):
    """A vehicle and its camera, as the episode loop drives it. Every method may be awaited
    from one task at a time; each has its own timeout and raises ``MissionError`` subclasses
    (``PlatformError``, ``PlatformTimeout``) when the vehicle does not do what was asked."""

    # True when the platform's coroutines compute in simulated time and never wait (the
    # episode then runs vision inline); False for a live vehicle (vision in a thread).
    in_simulated_time: bool

    @property
    def stereo_calibration(self) -> StereoCalibration | None:
        """The rectified pair's calibration when the camera is stereo, else None."""

    async def take_off(self, alt_m: float) -> FlightStatus:
        """Arm, climb to ``alt_m`` above the takeoff point, hold until settled."""

    async def act(self, action: Action) -> ActionReport:
        """Fly one velocity step along ``action``, then hold until settled (or timeout)."""

    async def frame(self, stereo: bool = False) -> Frames:
        """One frame taken at or after the end of the last action's settle."""

    async def fly_forward(self, distance_m: float) -> FlightStatus:
        """One straight move of ``distance_m`` along the heading, then hold."""

    async def land(self) -> FlightStatus:
        """Land where the vehicle is (no-op if crashed or on the ground)."""

    async def status(self) -> FlightStatus:
        """Now: time, position, crash and out-of-bounds flags."""


MAX_FORWARD_M = 50.0  # a longer "one straight move" is not a goal move of the spec's scenes


def check_forward_distance(distance_m: object) -> float:
    """``distance_m`` of a ``fly_forward``, refused with MissionConfigError unless in (0, 50] m."""
    if (
        isinstance(distance_m, bool)
        or not isinstance(distance_m, int | float)
        or not (math.isfinite(distance_m) and 0.0 < distance_m <= MAX_FORWARD_M)
    ):
        raise MissionConfigError(
            f"fly_forward: distance must be in (0, {MAX_FORWARD_M:g}] m, got {distance_m!r}"
        )
    return float(distance_m)


def forward_carrot(
    start_ned_m: Ned, yaw_rad: float, distance_m: float, pos_ned_m: Ned, lead_m: float
) -> tuple[Ned, bool]:
    """The position setpoint of the straight forward move, and whether the end is reached.

    The move is the segment from ``start_ned_m`` along the heading ``yaw_rad`` (NED,
    yaw 0 north) at the start's altitude. The setpoint runs ``lead_m`` ahead of the
    vehicle's progress along it (a position controller with gain P then flies at about
    P * lead_m) and stops at the end; sideways and vertically it stays on the line, so
    the move is straight whatever drift the vehicle had. Both platforms use it.
    """
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    progress_m = (pos_ned_m[0] - start_ned_m[0]) * c + (pos_ned_m[1] - start_ned_m[1]) * s
    along_m = min(max(progress_m, 0.0) + lead_m, distance_m)
    target = Ned(start_ned_m[0] + along_m * c, start_ned_m[1] + along_m * s, start_ned_m[2])
    return target, progress_m >= distance_m - 0.05
