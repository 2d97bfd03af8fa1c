"""Named vectors for the project's frames.

NED: north, east, down (world, metres from the takeoff point).
FRD: forward, right, down (body). Euler angles are roll, pitch, yaw in the
aerospace 3-2-1 convention; yaw 0 faces north, positive turns east.
The unit is carried by the name of the field holding the vector
(e.g. ``pos_ned_m: Ned``, ``rate_frd_radps: Frd``).
"""

from typing import NamedTuple


class Ned(NamedTuple):
    north: float
    east: float
    down: float


class Frd(NamedTuple):
    forward: float
    right: float
    down: float


class Euler(NamedTuple):
    roll: float
    pitch: float
    yaw: float
