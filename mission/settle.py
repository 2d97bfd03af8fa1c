"""When a hold has settled, when a climb has reached its altitude, when a move has stopped.

One detector for both platforms, so that what the in-process runs measure is what a flight
over MAVSDK does. Each platform feeds it samples of the vehicle (in-process: one per hold
check period of simulated time; over MAVSDK: one per telemetry sample) and acts on its
verdict; the thresholds are ``StepConfig``'s (mission.manoeuvres), and nothing else.

Settled (``SettleDetector``): for ``settle_dwell_s`` the speed stayed under
``settle_speed_mps`` and the roll and pitch rates under ``settle_rate_degps``, judged no
sooner than ``settle_min_s`` after the hold began; ``settle_timeout_s`` after it began,
not settled. A sample that completes the dwell settles the hold even if it is also the
timeout's sample.
"""

import math
from dataclasses import dataclass
from enum import Enum

from aircraft.frames import Ned
from mission.manoeuvres import StepConfig

# Simulated time is a float sum of check periods (0.04 s each): a settle_min_s or a dwell
# that is a whole number of periods must count as reached on its sample.
_TIME_SLACK_S = 1e-9


def speed_mps(vel_ned_mps: Ned) -> float:
    """The magnitude of a NED velocity."""
    n, e, d = vel_ned_mps
    return math.sqrt(n * n + e * e + d * d)


@dataclass(frozen=True, slots=True)
class MotionSample:
    """What the detector needs of one vehicle sample (the vehicle's clock).

    The rates are of roll and pitch, deg/s: the in-process platform gives the body rates
    (p, q), MAVSDK the derivatives of successive Euler angles; near level they agree.
    """

    time_s: float
    vel_ned_mps: Ned
    roll_rate_degps: float
    pitch_rate_degps: float


def is_calm(sample: MotionSample, step: StepConfig) -> bool:
    """Slower than ``settle_speed_mps`` and rolling and pitching slower than ``settle_rate_degps``."""
    return (
        speed_mps(sample.vel_ned_mps) < step.settle_speed_mps
        and abs(sample.roll_rate_degps) < step.settle_rate_degps
        and abs(sample.pitch_rate_degps) < step.settle_rate_degps
    )


class Verdict(Enum):
    HOLDING = "holding"  # not settled yet: feed the next sample
    SETTLED = "settled"
    TIMED_OUT = "timed out"  # settle_timeout_s passed without settling


class SettleDetector:
    """The settle of one hold that began at ``start_s`` (vehicle clock): ``update`` it with
    every sample until the verdict is not HOLDING."""

    def __init__(self, step: StepConfig, start_s: float) -> None:
        self._step = step
        self._start_s = start_s
        self._calm_since_s: float | None = None

    def update(self, sample: MotionSample) -> Verdict:
        step = self._step
        elapsed_s = sample.time_s - self._start_s
        if elapsed_s >= step.settle_min_s - _TIME_SLACK_S and is_calm(sample, step):
            if self._calm_since_s is None:
                self._calm_since_s = sample.time_s
            if sample.time_s - self._calm_since_s >= step.settle_dwell_s - _TIME_SLACK_S:
                return Verdict.SETTLED
        else:
            self._calm_since_s = None
        if elapsed_s >= step.settle_timeout_s - _TIME_SLACK_S:
            return Verdict.TIMED_OUT
        return Verdict.HOLDING


def reached_altitude(pos_ned_m: Ned, alt_m: float, step: StepConfig) -> bool:
    """The climb of a take-off has come within ``takeoff_alt_tolerance_m`` of ``alt_m``
    (above the takeoff point, NED down negative); the settle that follows does the rest."""
    return -pos_ned_m.down >= alt_m - step.takeoff_alt_tolerance_m


def stopped_after_move(vel_ned_mps: Ned, step: StepConfig) -> bool:
    """Slow enough, at the end of the straight forward move, to hand over to a hold."""
    return speed_mps(vel_ned_mps) < step.forward_end_speed_mps
