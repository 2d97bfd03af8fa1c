"""What the flight controller can be asked to do.

Every setpoint is a small frozen value checked when built: a NaN or infinite
field raises SetpointError, so nothing malformed reaches the controller.
Limits (tilt, speeds, yaw rate) are applied by the controller, not here.
"""

import math
from dataclasses import dataclass, fields

from aircraft.errors import SetpointError
from aircraft.frames import Frd, Ned


def _check_finite(obj: object) -> None:
    for f in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, f.name)
        items = value if isinstance(value, tuple) else (value,)
        for item in items:
            if isinstance(item, bool) or not isinstance(item, int | float):
                raise SetpointError(f"{type(obj).__name__}.{f.name} must be a number, got {item!r}")
            if not math.isfinite(item):
                raise SetpointError(f"{type(obj).__name__}.{f.name} must be finite, got {item!r}")


@dataclass(frozen=True, slots=True)
class Idle:
    """Motors at idle on the ground (armed but not flying), or off when disarmed."""


@dataclass(frozen=True, slots=True)
class Takeoff:
    alt_m: float  # height above the takeoff point to climb to, then hold

    def __post_init__(self) -> None:
        _check_finite(self)
        if self.alt_m <= 0.0:
            raise SetpointError(f"Takeoff.alt_m must be positive, got {self.alt_m}")


@dataclass(frozen=True, slots=True)
class Land:
    """Descend where the vehicle is and stop the motors after touchdown."""


@dataclass(frozen=True, slots=True)
class PositionNed:
    pos_ned_m: Ned
    yaw_rad: float

    def __post_init__(self) -> None:
        _check_finite(self)


@dataclass(frozen=True, slots=True)
class VelocityNed:
    vel_ned_mps: Ned
    yaw_rad: float

    def __post_init__(self) -> None:
        _check_finite(self)


@dataclass(frozen=True, slots=True)
class VelocityBody:
    """Velocity in the yaw-rotated body frame (forward, right, down), as MAVSDK's set_velocity_body."""

    vel_frd_mps: Frd
    yaw_rate_radps: float

    def __post_init__(self) -> None:
        _check_finite(self)


Setpoint = Idle | Takeoff | Land | PositionNed | VelocityNed | VelocityBody
