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


def _number_in(value: object, lo: float, hi: float) -> bool:
    """A finite real number (not a bool) in [lo, hi]."""
    return (
        not isinstance(value, bool)
        and isinstance(value, int | float)
        and math.isfinite(value)
        and lo <= value <= hi
    )


def _positive(owner: str, **values: float) -> None:
    for name, v in values.items():
        if not _number_in(v, 0.0, math.inf) or v == 0.0:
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
    A take-off climbs until ``takeoff_alt_tolerance_m`` below its altitude, then holds
    until settled; the forward move ends at its end point once slower than
    ``forward_end_speed_mps``. ``mission.settle`` applies all of these, on both platforms.
    """

    speed_mps: float = 0.4
    duration_s: float = 0.5
    settle_speed_mps: float = 0.05
    settle_rate_degps: float = 3.0
    settle_min_s: float = 0.3
    settle_dwell_s: float = 0.2
    settle_timeout_s: float = 6.0
    forward_speed_mps: float = 1.0  # the final straight move through (or past) the target
    # The climb ends this far below the take-off altitude (then the settle): the first frame
    # is taken within it of the decision altitude. PX4's and the SITL's HOLD after a
    # take-off hold the take-off altitude itself, so it is reached (docs/mission.md).
    takeoff_alt_tolerance_m: float = 0.05
    forward_end_speed_mps: float = 0.1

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
            takeoff_alt_tolerance_m=self.takeoff_alt_tolerance_m,
            forward_end_speed_mps=self.forward_end_speed_mps,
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


# Take-off and decision altitudes above the takeoff point: one range for the episode and
# both platforms. A scene's ceiling is its bounds' business: above it the episode is lost.
ALTITUDE_MIN_M = 0.3
ALTITUDE_MAX_M = 50.0
MAX_FORWARD_M = 50.0  # a longer "one straight move" is not a goal move of the spec's scenes


def check_altitude(alt_m: object, what: str) -> float:
    """``alt_m`` of a take-off or a decision, refused with MissionConfigError unless in
    [ALTITUDE_MIN_M, ALTITUDE_MAX_M]; ``what`` names it in the message."""
    if not _number_in(alt_m, ALTITUDE_MIN_M, ALTITUDE_MAX_M):
        raise MissionConfigError(
            f"{what} must be in [{ALTITUDE_MIN_M:g}, {ALTITUDE_MAX_M:g}] m, got {alt_m!r}"
        )
    return float(alt_m)  # type: ignore[arg-type]


def check_forward_distance(distance_m: object) -> float:
    """``distance_m`` of a ``fly_forward``, refused with MissionConfigError unless in (0, 50] m."""
    if not _number_in(distance_m, 0.0, MAX_FORWARD_M) or distance_m == 0.0:
        raise MissionConfigError(
            f"fly_forward: distance must be in (0, {MAX_FORWARD_M:g}] m, got {distance_m!r}"
        )
    return float(distance_m)  # type: ignore[arg-type]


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


@dataclass(frozen=True, slots=True)
class ForwardMove:
    """One ``fly_forward`` as both platforms fly it: the line, the setpoint's lead, the budget.

    ``lead_m`` = ``forward_speed_mps`` / the vehicle's own horizontal position gain (PX4's
    MPC_XY_P, 1/s), so that its position controller flies the move at about that speed;
    ``budget_s`` (vehicle time) is three times the distance at that speed, plus 10 s.
    """

    start_ned_m: Ned
    yaw_rad: float
    distance_m: float
    lead_m: float
    budget_s: float

    @classmethod
    def plan(
        cls,
        start_ned_m: Ned,
        yaw_rad: float,
        distance_m: object,
        step: StepConfig,
        pos_xy_gain_per_s: float,
    ) -> "ForwardMove":
        """The move from here; MissionConfigError for a bad distance or gain."""
        dist_m = check_forward_distance(distance_m)
        _positive("ForwardMove", pos_xy_gain_per_s=pos_xy_gain_per_s)
        return cls(
            start_ned_m,
            yaw_rad,
            dist_m,
            step.forward_speed_mps / pos_xy_gain_per_s,
            dist_m / step.forward_speed_mps * 3.0 + 10.0,
        )

    def setpoint(self, pos_ned_m: Ned) -> tuple[Ned, bool]:
        """The position setpoint for a vehicle at ``pos_ned_m``, and whether it has arrived."""
        return forward_carrot(
            self.start_ned_m, self.yaw_rad, self.distance_m, pos_ned_m, self.lead_m
        )
