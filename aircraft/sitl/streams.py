"""Telemetry: the autopilot component's message factory and per-link stream rates.

The messages themselves are built in status_messages, position_messages,
sensor_messages and info_messages (wire units: see aircraft.sitl.snapshot); the names
below stay importable from here.
"""

import time
from collections.abc import Callable

from pymavlink.dialects.v20 import common as mavlink

from aircraft.sitl import info_messages, position_messages, sensor_messages, status_messages
from aircraft.sitl.geo import LocalFrame
from aircraft.sitl.info_messages import CAPABILITIES, FLIGHT_SW_VERSION, pack_protocol_version
from aircraft.sitl.message_ids import (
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
from aircraft.sitl.sensor_messages import EARTH_FIELD_NED_GAUSS, isa_pressure_hpa
from aircraft.sitl.snapshot import UINT16_MAX, Snapshot, time_boot_ms
from aircraft.sitl.status_messages import PREARM_CHECK_BIT, SENSORS_PRESENT

__all__ = [
    "ALTITUDE",
    "ATTITUDE",
    "ATTITUDE_QUATERNION",
    "AUTOPILOT_VERSION",
    "BATTERY_STATUS",
    "CAPABILITIES",
    "DEFAULT_RATES_HZ",
    "EARTH_FIELD_NED_GAUSS",
    "EXTENDED_SYS_STATE",
    "FLIGHT_SW_VERSION",
    "GLOBAL_POSITION_INT",
    "GPS_RAW_INT",
    "HEARTBEAT",
    "HIGHRES_IMU",
    "HOME_POSITION",
    "LOCAL_POSITION_NED",
    "MAX_RATE_HZ",
    "ODOMETRY",
    "PREARM_CHECK_BIT",
    "PROTOCOL_VERSION",
    "SCALED_PRESSURE",
    "SENSORS_PRESENT",
    "SYS_STATUS",
    "UINT16_MAX",
    "VFR_HUD",
    "MessageFactory",
    "Snapshot",
    "StreamSchedule",
    "isa_pressure_hpa",
    "pack_protocol_version",
    "time_boot_ms",
]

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


class MessageFactory:
    """Builds each outgoing message of the autopilot component from a snapshot."""

    def __init__(self, local: LocalFrame, sys_id: int) -> None:
        self.local = local
        self.sys_id = sys_id
        self._uid = 0x4D3130305349544C + sys_id  # "M100SITL" + sysid: unique per instance
        self._builders: dict[int, Callable[[Snapshot], mavlink.MAVLink_message]] = {
            HEARTBEAT: self.heartbeat,
            SYS_STATUS: self.sys_status,
            GPS_RAW_INT: self.gps_raw_int,
            ATTITUDE: self.attitude,
            ATTITUDE_QUATERNION: self.attitude_quaternion,
            LOCAL_POSITION_NED: self.local_position_ned,
            GLOBAL_POSITION_INT: self.global_position_int,
            VFR_HUD: self.vfr_hud,
            BATTERY_STATUS: self.battery_status,
            AUTOPILOT_VERSION: self.autopilot_version,
            HOME_POSITION: self.home_position,
            EXTENDED_SYS_STATE: self.extended_sys_state,
            ODOMETRY: self.odometry,
            ALTITUDE: self.altitude,
            HIGHRES_IMU: self.highres_imu,
            SCALED_PRESSURE: self.scaled_pressure,
        }

    def can_build(self, msg_id: int) -> bool:
        return msg_id in self._builders or msg_id == PROTOCOL_VERSION

    def build(self, msg_id: int, snap: Snapshot) -> mavlink.MAVLink_message | None:
        builder = self._builders.get(msg_id)
        return None if builder is None else builder(snap)

    # Status (status_messages).
    def heartbeat(self, snap: Snapshot) -> mavlink.MAVLink_heartbeat_message:
        return status_messages.heartbeat(snap)

    def sys_status(self, snap: Snapshot) -> mavlink.MAVLink_sys_status_message:
        return status_messages.sys_status(snap)

    def battery_status(self, snap: Snapshot) -> mavlink.MAVLink_battery_status_message:
        return status_messages.battery_status(snap)

    def extended_sys_state(self, snap: Snapshot) -> mavlink.MAVLink_extended_sys_state_message:
        return status_messages.extended_sys_state(snap)

    # Position and attitude (position_messages).
    def gps_raw_int(self, snap: Snapshot) -> mavlink.MAVLink_gps_raw_int_message:
        return position_messages.gps_raw_int(self.local, snap)

    def global_position_int(self, snap: Snapshot) -> mavlink.MAVLink_global_position_int_message:
        return position_messages.global_position_int(self.local, snap)

    def local_position_ned(self, snap: Snapshot) -> mavlink.MAVLink_local_position_ned_message:
        return position_messages.local_position_ned(snap)

    def attitude(self, snap: Snapshot) -> mavlink.MAVLink_attitude_message:
        return position_messages.attitude(snap)

    def attitude_quaternion(self, snap: Snapshot) -> mavlink.MAVLink_attitude_quaternion_message:
        return position_messages.attitude_quaternion(snap)

    def vfr_hud(self, snap: Snapshot) -> mavlink.MAVLink_vfr_hud_message:
        return position_messages.vfr_hud(self.local, snap)

    # On request (sensor_messages, info_messages).
    def odometry(self, snap: Snapshot) -> mavlink.MAVLink_odometry_message:
        return sensor_messages.odometry(snap)

    def altitude(self, snap: Snapshot) -> mavlink.MAVLink_altitude_message:
        return sensor_messages.altitude(self.local, snap)

    def highres_imu(self, snap: Snapshot) -> mavlink.MAVLink_highres_imu_message:
        return sensor_messages.highres_imu(self.local, snap)

    def scaled_pressure(self, snap: Snapshot) -> mavlink.MAVLink_scaled_pressure_message:
        return sensor_messages.scaled_pressure(self.local, snap)

    def autopilot_version(self, snap: Snapshot) -> mavlink.MAVLink_autopilot_version_message:
        return info_messages.autopilot_version(self._uid)

    def home_position(self, snap: Snapshot) -> mavlink.MAVLink_home_position_message:
        return info_messages.home_position(self.local, snap)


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
