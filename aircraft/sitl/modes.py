"""PX4 flight modes and their HEARTBEAT.custom_mode encoding.

PX4 packs ``px4_custom_mode`` as a little-endian union {reserved: u16, main_mode: u8,
sub_mode: u8}, so custom_mode = (main << 16) | (sub << 24)  (src/modules/commander/
px4_custom_mode.h). Only the modes this SITL flies are members of :class:`Px4Mode`;
others decode to None.
"""

from enum import Enum, IntEnum


class MainMode(IntEnum):
    MANUAL = 1
    ALTCTL = 2
    POSCTL = 3
    AUTO = 4
    ACRO = 5
    OFFBOARD = 6
    STABILIZED = 7


class AutoSubMode(IntEnum):
    READY = 1
    TAKEOFF = 2
    LOITER = 3  # shown as HOLD by MAVSDK and QGroundControl
    MISSION = 4
    RTL = 5
    LAND = 6


class Px4Mode(Enum):
    """A PX4 mode as (main mode, sub mode); sub 0 for the non-auto modes."""

    MANUAL = (MainMode.MANUAL, 0)
    ALTCTL = (MainMode.ALTCTL, 0)
    POSCTL = (MainMode.POSCTL, 0)
    ORBIT = (MainMode.POSCTL, 1)  # PX4_CUSTOM_SUB_MODE_POSCTL_ORBIT (MAVSDK: Posctl)
    OFFBOARD = (MainMode.OFFBOARD, 0)
    READY = (MainMode.AUTO, AutoSubMode.READY)
    TAKEOFF = (MainMode.AUTO, AutoSubMode.TAKEOFF)
    HOLD = (MainMode.AUTO, AutoSubMode.LOITER)
    MISSION = (MainMode.AUTO, AutoSubMode.MISSION)
    RTL = (MainMode.AUTO, AutoSubMode.RTL)
    LAND = (MainMode.AUTO, AutoSubMode.LAND)

    @property
    def main_mode(self) -> int:
        return int(self.value[0])

    @property
    def sub_mode(self) -> int:
        return int(self.value[1])

    @property
    def custom_mode(self) -> int:
        return encode_custom_mode(self.main_mode, self.sub_mode)

    @classmethod
    def from_main_sub(cls, main_mode: int, sub_mode: int) -> "Px4Mode | None":
        """The mode for DO_SET_MODE's (param2, param3); None when PX4 has no such mode here."""
        for mode in cls:
            if mode.main_mode == main_mode and mode.sub_mode == sub_mode:
                return mode
        for mode in cls:  # a non-auto main mode with another sub mode: its plain mode
            if mode.main_mode == main_mode != MainMode.AUTO and mode.sub_mode == 0:
                return mode
        return None

    @classmethod
    def from_custom_mode(cls, custom_mode: int) -> "Px4Mode | None":
        main_mode, sub_mode = decode_custom_mode(custom_mode)
        return cls.from_main_sub(main_mode, sub_mode)


def encode_custom_mode(main_mode: int, sub_mode: int) -> int:
    if not (0 <= main_mode <= 255 and 0 <= sub_mode <= 255):
        raise ValueError(f"PX4 main/sub modes are bytes, got {main_mode}, {sub_mode}")
    return (main_mode << 16) | (sub_mode << 24)


def decode_custom_mode(custom_mode: int) -> tuple[int, int]:
    """(main, sub) from HEARTBEAT.custom_mode."""
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


# HEARTBEAT.base_mode flags (MAV_MODE_FLAG).
BASE_MODE_CUSTOM_MODE_ENABLED = 1
BASE_MODE_SAFETY_ARMED = 128


def base_mode(armed: bool) -> int:
    """PX4 always sets the custom-mode flag (without it MAVSDK reports the mode UNKNOWN)."""
    return BASE_MODE_CUSTOM_MODE_ENABLED | (BASE_MODE_SAFETY_ARMED if armed else 0)
