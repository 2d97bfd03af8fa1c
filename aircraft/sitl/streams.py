"""What the autopilot component streams: the message factory (message id -> message
from a snapshot; the builders are aircraft.sitl.telemetry's) and each link's schedule
of message intervals.
"""

import time
from collections.abc import Callable
from functools import partial

from pymavlink.dialects.v20 import common as mavlink

from aircraft.sitl import telemetry
from aircraft.sitl.commander import Snapshot
from aircraft.sitl.geo import LocalFrame
from aircraft.sitl.protocol import (
    ALTITUDE,
    ATTITUDE,
    ATTITUDE_QUATERNION,
    AUTOPILOT_VERSION,
    BATTERY_STATUS,
    EXTENDED_SYS_STATE,
    GLOBAL_POSITION_INT,
    GPS_RAW_INT,
    HEARTBEAT,
    HIGHRES_IMU,
    HOME_POSITION,
    LOCAL_POSITION_NED,
    ODOMETRY,
    PROTOCOL_VERSION,
    SCALED_PRESSURE,
    SYS_STATUS,
    VFR_HUD,
)

# Default rates (Hz) per link, like PX4's "onboard"/"normal" MAVLink modes but lighter.
DEFAULT_RATES_HZ: dict[int, float] = {
    HEARTBEAT: 1.0,
    SYS_STATUS: 2.0,
    EXTENDED_SYS_STATE: 1.0,
    GLOBAL_POSITION_INT: 20.0,
    LOCAL_POSITION_NED: 20.0,
    ATTITUDE: 20.0,
    ATTITUDE_QUATERNION: 10.0,
    HOME_POSITION: 0.5,
    GPS_RAW_INT: 5.0,
    BATTERY_STATUS: 1.0,
    VFR_HUD: 4.0,
}
MAX_RATE_HZ = 200.0


Builder = Callable[[Snapshot], mavlink.MAVLink_message]


class MessageFactory:
    """Builds each message the autopilot component sends from a snapshot, by message id
    (PROTOCOL_VERSION is packed apart: aircraft.sitl.telemetry.pack_protocol_version)."""

    def __init__(self, local: LocalFrame, sys_id: int) -> None:
        uid = 0x4D3130305349544C + sys_id  # "M100SITL" + sysid: unique per instance
        self._builders: dict[int, Builder] = {
            HEARTBEAT: telemetry.heartbeat,
            SYS_STATUS: telemetry.sys_status,
            BATTERY_STATUS: telemetry.battery_status,
            EXTENDED_SYS_STATE: telemetry.extended_sys_state,
            GPS_RAW_INT: partial(telemetry.gps_raw_int, local),
            GLOBAL_POSITION_INT: partial(telemetry.global_position_int, local),
            LOCAL_POSITION_NED: telemetry.local_position_ned,
            ATTITUDE: telemetry.attitude,
            ATTITUDE_QUATERNION: telemetry.attitude_quaternion,
            VFR_HUD: partial(telemetry.vfr_hud, local),
            ODOMETRY: telemetry.odometry,
            ALTITUDE: partial(telemetry.altitude, local),
            HIGHRES_IMU: partial(telemetry.highres_imu, local),
            SCALED_PRESSURE: partial(telemetry.scaled_pressure, local),
            AUTOPILOT_VERSION: lambda _snap: telemetry.autopilot_version(uid),
            HOME_POSITION: partial(telemetry.home_position, local),
        }

    def can_build(self, msg_id: int) -> bool:
        return msg_id in self._builders or msg_id == PROTOCOL_VERSION

    def build(self, msg_id: int, snap: Snapshot) -> mavlink.MAVLink_message | None:
        builder = self._builders.get(msg_id)
        return None if builder is None else builder(snap)


class StreamSchedule:
    """Per-link message intervals (SET_MESSAGE_INTERVAL) and due times (wall clock)."""

    def __init__(self, rates_hz: dict[int, float] | None = None) -> None:
        self._defaults_s = {
            mid: 1.0 / hz
            for mid, hz in (DEFAULT_RATES_HZ if rates_hz is None else rates_hz).items()
        }
        self._intervals_s: dict[int, float] = dict(self._defaults_s)
        self._next_s: dict[int, float] = {}

    def interval_s(self, msg_id: int) -> float | None:
        return self._intervals_s.get(msg_id)

    def set_interval_us(self, msg_id: int, interval_us: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL: -1 stops, 0 restores the default, >0 sets it."""
        if interval_us < 0:
            self._intervals_s.pop(msg_id, None)
            self._next_s.pop(msg_id, None)
        elif interval_us == 0:
            if msg_id in self._defaults_s:
                self._intervals_s[msg_id] = self._defaults_s[msg_id]
            else:
                self._intervals_s.pop(msg_id, None)
        else:
            self._intervals_s[msg_id] = max(interval_us * 1e-6, 1.0 / MAX_RATE_HZ)
            self._next_s[msg_id] = time.monotonic()

    def due(self, now_s: float) -> list[int]:
        """Message ids due now (and schedules their next time)."""
        due: list[int] = []
        for msg_id, interval_s in self._intervals_s.items():
            next_s = self._next_s.get(msg_id, now_s)
            if now_s >= next_s:
                due.append(msg_id)
                # Keep the phase unless we fell far behind.
                next_s += interval_s
                self._next_s[msg_id] = next_s if next_s > now_s else now_s + interval_s
        return due

    def next_due_s(self, now_s: float) -> float:
        if not self._intervals_s:
            return now_s + 0.1
        return min(self._next_s.get(m, now_s) for m in self._intervals_s)
