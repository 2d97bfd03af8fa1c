"""Vehicle information sent on request: AUTOPILOT_VERSION, HOME_POSITION, PROTOCOL_VERSION."""

import struct

from pymavlink.dialects.v20 import common as mavlink
from pymavlink.generator.mavcrc import x25crc

from aircraft.sitl.geo import LocalFrame
from aircraft.sitl.message_ids import PROTOCOL_VERSION
from aircraft.sitl.snapshot import Snapshot, clamp_int, deg_e7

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


def autopilot_version(uid: int) -> mavlink.MAVLink_autopilot_version_message:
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
        uid,
        [0] * 18,
    )


def home_position(local: LocalFrame, snap: Snapshot) -> mavlink.MAVLink_home_position_message:
    home = local.home
    return mavlink.MAVLink_home_position_message(
        deg_e7(home.lat_deg),
        deg_e7(home.lon_deg),
        clamp_int(home.alt_amsl_m * 1000.0, -(2**31), 2**31 - 1),
        0.0,
        0.0,
        0.0,
        [1.0, 0.0, 0.0, 0.0],
        0.0,
        0.0,
        0.0,
        int(snap.state.time_s * 1e6),
    )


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
