"""The vehicle snapshot the physics thread publishes, and the wire's integer helpers.

Units on the wire (MAVLink common): lat/lon degE7, altitudes mm, speeds cm/s in
GLOBAL_POSITION_INT and GPS_RAW_INT, headings cdeg; SI elsewhere. ``time_boot_ms`` is
simulated time (MAVSDK does not check it against the wall clock).
"""

import math
from dataclasses import dataclass

from aircraft.sitl.commander_types import LandedState
from aircraft.sitl.modes import Px4Mode
from aircraft.state import VehicleState

UINT16_MAX = 0xFFFF


@dataclass(frozen=True, slots=True)
class Snapshot:
    """What the physics thread last published; read by the MAVLink side."""

    state: VehicleState
    mode: Px4Mode
    armed: bool
    crashed: bool
    landed_state: LandedState
    wall_s: float  # time.monotonic() at publication


def clamp_int(value: float, lo: int, hi: int) -> int:
    if not math.isfinite(value):
        return lo
    return max(lo, min(hi, round(value)))


def deg_e7(deg: float) -> int:
    return clamp_int(deg * 1e7, -(2**31), 2**31 - 1)


def time_boot_ms(snap: Snapshot) -> int:
    return int(snap.state.time_s * 1000.0) & 0xFFFFFFFF
