"""MAVLink enums, events and interfaces the commander shares with the MAVLink side."""

from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum
from typing import Protocol

from aircraft.frames import Ned
from aircraft.setpoints import Setpoint


class MavResult(IntEnum):
    """MAV_RESULT values for COMMAND_ACK."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5


class Severity(IntEnum):
    """MAV_SEVERITY values for STATUSTEXT."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6


class LandedState(IntEnum):
    """MAV_LANDED_STATE values for EXTENDED_SYS_STATE."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


@dataclass(frozen=True, slots=True)
class StatusEvent:
    severity: Severity
    text: str


@dataclass(frozen=True, slots=True)
class VehicleChanged:
    """Mode or arming changed: send a HEARTBEAT at once."""


Event = StatusEvent | VehicleChanged


class SimControl(Protocol):
    """The part of aircraft.simulator.Simulator the commander drives."""

    def arm(self) -> None: ...
    def disarm(self) -> None: ...
    def set_setpoint(self, sp: Setpoint) -> None: ...
    def crash(self, reason: str) -> None: ...


CollisionChecker = Callable[[Ned, float], str | None]
