"""Position and attitude messages: GPS_RAW_INT, GLOBAL_POSITION_INT, LOCAL_POSITION_NED,
ATTITUDE, ATTITUDE_QUATERNION, VFR_HUD (wire units: see aircraft.sitl.snapshot)."""

import math

from pymavlink.dialects.v20 import common as mavlink

from aircraft.frames import heading_deg
from aircraft.sitl.geo import LocalFrame
from aircraft.sitl.snapshot import (
    UINT16_MAX,
    Snapshot,
    clamp_int,
    deg_e7,
    time_boot_ms,
)


def gps_raw_int(local: LocalFrame, snap: Snapshot) -> mavlink.MAVLink_gps_raw_int_message:
    state = snap.state
    geo = local.to_geodetic(state.pos_ned_m)
    vn, ve = state.vel_ned_mps.north, state.vel_ned_mps.east
    ground_speed_mps = math.hypot(vn, ve)
    cog_cdeg = clamp_int(heading_deg(math.atan2(ve, vn)) * 100.0, 0, 35999)
    return mavlink.MAVLink_gps_raw_int_message(
        int(state.time_s * 1e6),
        3,  # GPS_FIX_TYPE_3D_FIX
        deg_e7(geo.lat_deg),
        deg_e7(geo.lon_deg),
        clamp_int(geo.alt_amsl_m * 1000.0, -(2**31), 2**31 - 1),
        80,  # HDOP * 100
        120,  # VDOP * 100
        clamp_int(ground_speed_mps * 100.0, 0, UINT16_MAX - 1),
        cog_cdeg if ground_speed_mps > 0.1 else UINT16_MAX,
        12,
        clamp_int(geo.alt_amsl_m * 1000.0, -(2**31), 2**31 - 1),
        300,  # h_acc, mm
        500,  # v_acc, mm
        100,  # vel_acc, mm/s
        0,
        0,
    )


def global_position_int(
    local: LocalFrame, snap: Snapshot
) -> mavlink.MAVLink_global_position_int_message:
    s = snap.state
    geo = local.to_geodetic(s.pos_ned_m)
    return mavlink.MAVLink_global_position_int_message(
        time_boot_ms(snap),
        deg_e7(geo.lat_deg),
        deg_e7(geo.lon_deg),
        clamp_int(geo.alt_amsl_m * 1000.0, -(2**31), 2**31 - 1),
        clamp_int(-s.pos_ned_m.down * 1000.0, -(2**31), 2**31 - 1),
        clamp_int(s.vel_ned_mps.north * 100.0, -32768, 32767),
        clamp_int(s.vel_ned_mps.east * 100.0, -32768, 32767),
        clamp_int(s.vel_ned_mps.down * 100.0, -32768, 32767),
        clamp_int(heading_deg(s.euler_rad.yaw) * 100.0, 0, 35999),
    )


def local_position_ned(snap: Snapshot) -> mavlink.MAVLink_local_position_ned_message:
    s = snap.state
    return mavlink.MAVLink_local_position_ned_message(
        time_boot_ms(snap), *s.pos_ned_m, *s.vel_ned_mps
    )


def attitude(snap: Snapshot) -> mavlink.MAVLink_attitude_message:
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


def attitude_quaternion(snap: Snapshot) -> mavlink.MAVLink_attitude_quaternion_message:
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


def vfr_hud(local: LocalFrame, snap: Snapshot) -> mavlink.MAVLink_vfr_hud_message:
    s = snap.state
    ground_speed_mps = math.hypot(s.vel_ned_mps.north, s.vel_ned_mps.east)
    geo = local.to_geodetic(s.pos_ned_m)
    # Throttle: mean motor current as a share of the largest seen (no throttle signal).
    return mavlink.MAVLink_vfr_hud_message(
        ground_speed_mps,  # no airspeed sensor: ground speed
        ground_speed_mps,
        clamp_int(heading_deg(s.euler_rad.yaw), 0, 359),
        0 if not snap.armed else clamp_int(50.0 * sum(s.motor_rpm) / 4.0 / 5000.0, 0, 100),
        geo.alt_amsl_m,
        -s.vel_ned_mps.down,
    )
