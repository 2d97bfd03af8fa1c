"""Messages sent when a client asks for them (an interval or REQUEST_MESSAGE), from the
true state, noise-free: ODOMETRY, ALTITUDE, HIGHRES_IMU, SCALED_PRESSURE."""

import math

from pymavlink.dialects.v20 import common as mavlink

from aircraft.frames import Ned, ned_to_frd
from aircraft.sitl.geo import LocalFrame
from aircraft.sitl.snapshot import Snapshot, time_boot_ms


def odometry(snap: Snapshot) -> mavlink.MAVLink_odometry_message:
    """Pose in LOCAL_NED, velocity and rates in the body frame (BODY_FRD), as PX4."""
    s = snap.state
    vel_frd = ned_to_frd(s.vel_ned_mps, s.quat_wxyz)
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


def altitude(local: LocalFrame, snap: Snapshot) -> mavlink.MAVLink_altitude_message:
    s = snap.state
    amsl_m = local.home.alt_amsl_m - s.pos_ned_m.down
    height_m = -s.pos_ned_m.down
    return mavlink.MAVLink_altitude_message(
        int(s.time_s * 1e6), amsl_m, amsl_m, height_m, height_m, height_m, height_m
    )


def highres_imu(local: LocalFrame, snap: Snapshot) -> mavlink.MAVLink_highres_imu_message:
    """Accelerometer (specific force), gyro, magnetometer (the Earth's field turned into
    the body frame) and barometer (ISA) from the true state: noise-free."""
    s = snap.state
    mag = ned_to_frd(EARTH_FIELD_NED_GAUSS, s.quat_wxyz)
    amsl_m = local.home.alt_amsl_m - s.pos_ned_m.down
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


def scaled_pressure(local: LocalFrame, snap: Snapshot) -> mavlink.MAVLink_scaled_pressure_message:
    amsl_m = local.home.alt_amsl_m - snap.state.pos_ned_m.down
    return mavlink.MAVLink_scaled_pressure_message(
        time_boot_ms(snap), isa_pressure_hpa(amsl_m), 0.0, 2000, 0
    )


# The Earth's field at home in gauss, NED (a mid-latitude figure: 0.21 north, 0.43 down).
EARTH_FIELD_NED_GAUSS = Ned(0.21, 0.0, 0.43)


def isa_pressure_hpa(alt_amsl_m: float) -> float:
    """International Standard Atmosphere static pressure (troposphere)."""
    return 1013.25 * max(1.0 - 2.25577e-5 * alt_amsl_m, 0.01) ** 5.25588
