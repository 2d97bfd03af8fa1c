"""Status messages: HEARTBEAT, SYS_STATUS, BATTERY_STATUS, EXTENDED_SYS_STATE."""

from pymavlink.dialects.v20 import common as mavlink

from aircraft.sitl.modes import base_mode
from aircraft.sitl.snapshot import UINT16_MAX, Snapshot, clamp_int

# SYS_STATUS sensor bits (MAV_SYS_STATUS_SENSOR): 3D gyro 0x1, accel 0x2, mag 0x4,
# absolute pressure 0x8, GPS 0x20, AHRS 0x200000, battery 0x2000000, pre-arm check
# 0x10000000. MAVSDK's health: GPS -> global position ok, pre-arm -> armable.
SENSORS_PRESENT = 0x0220002F | 0x10000000
PREARM_CHECK_BIT = 0x10000000


def heartbeat(snap: Snapshot) -> mavlink.MAVLink_heartbeat_message:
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


def sys_status(snap: Snapshot) -> mavlink.MAVLink_sys_status_message:
    battery = snap.state.battery
    health = SENSORS_PRESENT if not snap.crashed else SENSORS_PRESENT & ~PREARM_CHECK_BIT
    return mavlink.MAVLink_sys_status_message(
        SENSORS_PRESENT,
        SENSORS_PRESENT,
        health,
        100,  # load, per mille
        clamp_int(battery.voltage_v * 1000.0, 0, UINT16_MAX - 1),
        clamp_int(battery.current_a * 100.0, -1, 32767),
        clamp_int(battery.remaining_frac * 100.0, 0, 100),
        0,
        0,
        0,
        0,
        0,
        0,
    )


def battery_status(snap: Snapshot) -> mavlink.MAVLink_battery_status_message:
    b = snap.state.battery
    # Cell voltages unknown: the pack voltage in cell 0, the rest UINT16_MAX (MAVLink).
    voltages = [clamp_int(b.voltage_v * 1000.0, 0, UINT16_MAX - 1)] + [UINT16_MAX] * 9
    return mavlink.MAVLink_battery_status_message(
        0,
        mavlink.MAV_BATTERY_FUNCTION_ALL,
        mavlink.MAV_BATTERY_TYPE_LIPO,
        32767,  # temperature unknown (INT16_MAX)
        voltages,
        clamp_int(b.current_a * 100.0, -1, 32767),
        clamp_int(b.used_mah, 0, 2**31 - 1),
        -1,
        clamp_int(b.remaining_frac * 100.0, 0, 100),
        0,
        mavlink.MAV_BATTERY_CHARGE_STATE_OK,
        [0, 0, 0, 0],
        0,
        0,
    )


def extended_sys_state(snap: Snapshot) -> mavlink.MAVLink_extended_sys_state_message:
    return mavlink.MAVLink_extended_sys_state_message(
        mavlink.MAV_VTOL_STATE_UNDEFINED, int(snap.landed_state)
    )
