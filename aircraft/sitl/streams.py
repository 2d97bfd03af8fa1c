"""Telemetry messages built from the vehicle snapshot, and per-link stream rates.

Units on the wire (MAVLink common): lat/lon degE7, altitudes mm, speeds cm/s in
GLOBAL_POSITION_INT and GPS_RAW_INT, headings cdeg; SI elsewhere. ``time_boot_ms`` is
simulated time (MAVSDK does not check it against the wall clock).
"""

import math
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink
from pymavlink.generator.mavcrc import x25crc

from aircraft.sitl.commander import LandedState
from aircraft.sitl.geo import LocalFrame
from aircraft.sitl.modes import FlightMode, base_mode
from aircraft.state import VehicleState

# SYS_STATUS sensor bits (MAV_SYS_STATUS_SENSOR): 3D gyro 0x1, accel 0x2, mag 0x4,
# absolute pressure 0x8, GPS 0x20, AHRS 0x200000, battery 0x2000000, pre-arm check
# 0x10000000. MAVSDK's health: GPS -> global position ok, pre-arm -> armable.
SENSORS_PRESENT = 0x0220002F | 0x10000000
PREARM_CHECK_BIT = 0x10000000

UINT16_MAX = 0xFFFF

# Message ids this vehicle can stream or send on request.
HEARTBEAT = 0
SYS_STATUS = 1
GPS_RAW_INT = 24
ATTITUDE = 30
ATTITUDE_QUATERNION = 31
LOCAL_POSITION_NED = 32
GLOBAL_POSITION_INT = 33
VFR_HUD = 74
HIGHRES_IMU = 105
ALTITUDE = 141
SCALED_PRESSURE = 29
ODOMETRY = 331
BATTERY_STATUS = 147
AUTOPILOT_VERSION = 148
HOME_POSITION = 242
EXTENDED_SYS_STATE = 245
PROTOCOL_VERSION = 300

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

# PX4-style version word: major.minor.patch.type (0xFF = release).
FLIGHT_SW_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | 0xFF
CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
)


@dataclass(frozen=True, slots=True)
class Snapshot:
    """What the physics thread last published; read by the MAVLink side."""

    state: VehicleState
    mode: FlightMode
    armed: bool
    crashed: bool
    landed_state: LandedState
    wall_s: float  # time.monotonic() at publication


def _clamp_int(value: float, lo: int, hi: int) -> int:
    if not math.isfinite(value):
        return lo
    return max(lo, min(hi, round(value)))


def _deg_e7(deg: float) -> int:
    return _clamp_int(deg * 1e7, -(2**31), 2**31 - 1)


def _heading_deg(yaw_rad: float) -> float:
    return math.degrees(yaw_rad) % 360.0


def time_boot_ms(snap: Snapshot) -> int:
    return int(snap.state.time_s * 1000.0) & 0xFFFFFFFF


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

    def heartbeat(self, snap: Snapshot) -> mavlink.MAVLink_heartbeat_message:
        if snap.crashed:
            status = mavlink.MAV_STATE_CRITICAL
        elif snap.armed:
            status = mavlink.MAV_STATE_ACTIVE
        else:
            status = mavlink.MAV_STATE_STANDBY
        return mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_QUADROTOR,
            mavlink.MAV_AUTOPILOT_PX4,
            base_mode(snap.armed),
            snap.mode.custom_mode,
            status,
            3,
        )

    def sys_status(self, snap: Snapshot) -> mavlink.MAVLink_sys_status_message:
        battery = snap.state.battery
        health = SENSORS_PRESENT if not snap.crashed else SENSORS_PRESENT & ~PREARM_CHECK_BIT
        return mavlink.MAVLink_sys_status_message(
            SENSORS_PRESENT,
            SENSORS_PRESENT,
            health,
            100,  # load, per mille
            _clamp_int(battery.voltage_v * 1000.0, 0, UINT16_MAX - 1),
            _clamp_int(battery.current_a * 100.0, -1, 32767),
            _clamp_int(battery.remaining_frac * 100.0, 0, 100),
            0,
            0,
            0,
            0,
            0,
            0,
        )

    def gps_raw_int(self, snap: Snapshot) -> mavlink.MAVLink_gps_raw_int_message:
        state = snap.state
        geo = self.local.to_geodetic(state.pos_ned_m)
        vn, ve = state.vel_ned_mps.north, state.vel_ned_mps.east
        ground_speed_mps = math.hypot(vn, ve)
        cog_cdeg = _clamp_int(math.degrees(math.atan2(ve, vn)) % 360.0 * 100.0, 0, 35999)
        return mavlink.MAVLink_gps_raw_int_message(
            int(state.time_s * 1e6),
            3,  # GPS_FIX_TYPE_3D_FIX
            _deg_e7(geo.lat_deg),
            _deg_e7(geo.lon_deg),
            _clamp_int(geo.alt_amsl_m * 1000.0, -(2**31), 2**31 - 1),
            80,  # HDOP * 100
            120,  # VDOP * 100
            _clamp_int(ground_speed_mps * 100.0, 0, UINT16_MAX - 1),
            cog_cdeg if ground_speed_mps > 0.1 else UINT16_MAX,
            12,
            _clamp_int(geo.alt_amsl_m * 1000.0, -(2**31), 2**31 - 1),
            300,  # h_acc, mm
            500,  # v_acc, mm
            100,  # vel_acc, mm/s
            0,
            0,
        )

    def attitude(self, snap: Snapshot) -> mavlink.MAVLink_attitude_message:
        s = snap.state
        return mavlink.MAVLink_attitude_message(
            time_boot_ms(snap),
            s.euler_rad.roll,
            s.euler_rad.pitch,
            s.euler_rad.yaw,
            s.rate_frd_radps.forward,
            s.rate_frd_radps.right,
            s.rate_frd_radps.down,
        )

    def attitude_quaternion(self, snap: Snapshot) -> mavlink.MAVLink_attitude_quaternion_message:
        s = snap.state
        w, x, y, z = s.quat_wxyz
        return mavlink.MAVLink_attitude_quaternion_message(
            time_boot_ms(snap),
            w,
            x,
            y,
            z,
            s.rate_frd_radps.forward,
            s.rate_frd_radps.right,
            s.rate_frd_radps.down,
            [0.0, 0.0, 0.0, 0.0],
        )

    def local_position_ned(self, snap: Snapshot) -> mavlink.MAVLink_local_position_ned_message:
        s = snap.state
        return mavlink.MAVLink_local_position_ned_message(
            time_boot_ms(snap), *s.pos_ned_m, *s.vel_ned_mps
        )

    def global_position_int(self, snap: Snapshot) -> mavlink.MAVLink_global_position_int_message:
        s = snap.state
        geo = self.local.to_geodetic(s.pos_ned_m)
        return mavlink.MAVLink_global_position_int_message(
            time_boot_ms(snap),
            _deg_e7(geo.lat_deg),
            _deg_e7(geo.lon_deg),
            _clamp_int(geo.alt_amsl_m * 1000.0, -(2**31), 2**31 - 1),
            _clamp_int(-s.pos_ned_m.down * 1000.0, -(2**31), 2**31 - 1),
            _clamp_int(s.vel_ned_mps.north * 100.0, -32768, 32767),
            _clamp_int(s.vel_ned_mps.east * 100.0, -32768, 32767),
            _clamp_int(s.vel_ned_mps.down * 100.0, -32768, 32767),
            _clamp_int(_heading_deg(s.euler_rad.yaw) * 100.0, 0, 35999),
        )

    def vfr_hud(self, snap: Snapshot) -> mavlink.MAVLink_vfr_hud_message:
        s = snap.state
        ground_speed_mps = math.hypot(s.vel_ned_mps.north, s.vel_ned_mps.east)
        geo = self.local.to_geodetic(s.pos_ned_m)
        # Throttle: mean motor current as a share of the largest seen (no throttle signal).
        return mavlink.MAVLink_vfr_hud_message(
            ground_speed_mps,  # no airspeed sensor: ground speed
            ground_speed_mps,
            _clamp_int(_heading_deg(s.euler_rad.yaw), 0, 359),
            0 if not snap.armed else _clamp_int(50.0 * sum(s.motor_rpm) / 4.0 / 5000.0, 0, 100),
            geo.alt_amsl_m,
            -s.vel_ned_mps.down,
        )

    def battery_status(self, snap: Snapshot) -> mavlink.MAVLink_battery_status_message:
        b = snap.state.battery
        # Cell voltages unknown: the pack voltage in cell 0, the rest UINT16_MAX (MAVLink).
        voltages = [_clamp_int(b.voltage_v * 1000.0, 0, UINT16_MAX - 1)] + [UINT16_MAX] * 9
        return mavlink.MAVLink_battery_status_message(
            0,
            mavlink.MAV_BATTERY_FUNCTION_ALL,
            mavlink.MAV_BATTERY_TYPE_LIPO,
            32767,  # temperature unknown (INT16_MAX)
            voltages,
            _clamp_int(b.current_a * 100.0, -1, 32767),
            _clamp_int(b.used_mah, 0, 2**31 - 1),
            -1,
            _clamp_int(b.remaining_frac * 100.0, 0, 100),
            0,
            mavlink.MAV_BATTERY_CHARGE_STATE_OK,
            [0, 0, 0, 0],
            0,
            0,
        )

    def autopilot_version(self, snap: Snapshot) -> mavlink.MAVLink_autopilot_version_message:
        return mavlink.MAVLink_autopilot_version_message(
            CAPABILITIES,
            FLIGHT_SW_VERSION,
            0,
            0,
            0,
            [0] * 8,
            [0] * 8,
            [0] * 8,
            0,
            0,
            self._uid,
            [0] * 18,
        )

    def home_position(self, snap: Snapshot) -> mavlink.MAVLink_home_position_message:
        home = self.local.home
        return mavlink.MAVLink_home_position_message(
            _deg_e7(home.lat_deg),
            _deg_e7(home.lon_deg),
            _clamp_int(home.alt_amsl_m * 1000.0, -(2**31), 2**31 - 1),
            0.0,
            0.0,
            0.0,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
            int(snap.state.time_s * 1e6),
        )

    def odometry(self, snap: Snapshot) -> mavlink.MAVLink_odometry_message:
        """Pose in LOCAL_NED, velocity and rates in the body frame (BODY_FRD), as PX4."""
        s = snap.state
        vel_frd = _rotate_ned_to_body(s.quat_wxyz, tuple(s.vel_ned_mps))
        return mavlink.MAVLink_odometry_message(
            int(s.time_s * 1e6),
            mavlink.MAV_FRAME_LOCAL_NED,
            mavlink.MAV_FRAME_BODY_FRD,
            *s.pos_ned_m,
            list(s.quat_wxyz),
            *vel_frd,
            *s.rate_frd_radps,
            [math.nan] + [0.0] * 20,  # covariance unknown (first element NaN)
            [math.nan] + [0.0] * 20,
            0,
            mavlink.MAV_ESTIMATOR_TYPE_NAIVE,
            100,
        )

    def altitude(self, snap: Snapshot) -> mavlink.MAVLink_altitude_message:
        s = snap.state
        amsl_m = self.local.home.alt_amsl_m - s.pos_ned_m.down
        height_m = -s.pos_ned_m.down
        return mavlink.MAVLink_altitude_message(
            int(s.time_s * 1e6), amsl_m, amsl_m, height_m, height_m, height_m, height_m
        )

    def highres_imu(self, snap: Snapshot) -> mavlink.MAVLink_highres_imu_message:
        """Accelerometer (specific force), gyro, magnetometer (the Earth's field turned into
        the body frame) and barometer (ISA) from the true state: noise-free."""
        s = snap.state
        mag = _rotate_ned_to_body(s.quat_wxyz, EARTH_FIELD_NED_GAUSS)
        amsl_m = self.local.home.alt_amsl_m - s.pos_ned_m.down
        return mavlink.MAVLink_highres_imu_message(
            int(s.time_s * 1e6),
            *s.accel_frd_mps2,
            *s.rate_frd_radps,
            *mag,
            isa_pressure_hpa(amsl_m),
            0.0,
            amsl_m,
            20.0,
            0x1FFF,
            0,
        )

    def scaled_pressure(self, snap: Snapshot) -> mavlink.MAVLink_scaled_pressure_message:
        amsl_m = self.local.home.alt_amsl_m - snap.state.pos_ned_m.down
        return mavlink.MAVLink_scaled_pressure_message(
            time_boot_ms(snap), isa_pressure_hpa(amsl_m), 0.0, 2000, 0
        )

    def extended_sys_state(self, snap: Snapshot) -> mavlink.MAVLink_extended_sys_state_message:
        return mavlink.MAVLink_extended_sys_state_message(
            mavlink.MAV_VTOL_STATE_UNDEFINED, int(snap.landed_state)
        )


def _rotate_ned_to_body(
    quat_wxyz: tuple[float, float, float, float], v_ned: tuple[float, float, float]
) -> tuple[float, float, float]:
    """v in the body (FRD) frame: R(q)^T v, q the body-to-NED rotation (scalar first)."""
    w, x, y, z = quat_wxyz
    # Rows of R^T are the columns of R (body axes expressed in NED).
    r = (
        (1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)),
        (2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)),
        (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)),
    )
    return tuple(sum(row[i] * v_ned[i] for i in range(3)) for row in r)  # type: ignore[return-value]


# The Earth's field at home in gauss, NED (a mid-latitude figure: 0.21 north, 0.43 down).
EARTH_FIELD_NED_GAUSS = (0.21, 0.0, 0.43)


def isa_pressure_hpa(alt_amsl_m: float) -> float:
    """International Standard Atmosphere static pressure (troposphere)."""
    return 1013.25 * max(1.0 - 2.25577e-5 * alt_amsl_m, 0.01) ** 5.25588


def pack_protocol_version(sys_id: int, comp_id: int, seq: int) -> bytes:
    """PROTOCOL_VERSION (300) as a MAVLink 2 packet (pymavlink's common lacks it).

    Payload <HHH8s8s: version, min_version, max_version, spec and library hashes;
    CRC_EXTRA 217 (message definition, common.xml).
    """
    payload = struct.pack("<HHH8s8s", 200, 100, 200, b"\0" * 8, b"\0" * 8)
    payload = payload.rstrip(b"\0") or b"\0"  # MAVLink 2 truncates trailing zeros
    msg_id = PROTOCOL_VERSION
    header = struct.pack(
        "<BBBBBBBHB",
        0xFD,
        len(payload),
        0,
        0,
        seq & 0xFF,
        sys_id,
        comp_id,
        msg_id & 0xFFFF,
        msg_id >> 16,
    )
    crc = x25crc(header[1:] + payload)
    crc.accumulate(bytes([217]))
    return header + payload + struct.pack("<H", crc.crc)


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
