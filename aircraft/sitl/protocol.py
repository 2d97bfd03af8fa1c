"""MAVLink values (common.xml) the SITL speaks that are not PX4 modes (aircraft.sitl.modes):
the ids of the messages it sends, MAV_RESULT, MAV_SEVERITY and MAV_LANDED_STATE.

Each value has its home here; the commander, the commands, the camera component and the
message builders import it.
"""

from enum import IntEnum

# Message ids this vehicle can stream or send on request.
HEARTBEAT = 0
SYS_STATUS = 1
GPS_RAW_INT = 24
SCALED_PRESSURE = 29
ATTITUDE = 30
ATTITUDE_QUATERNION = 31
LOCAL_POSITION_NED = 32
GLOBAL_POSITION_INT = 33
VFR_HUD = 74
HIGHRES_IMU = 105
ALTITUDE = 141
BATTERY_STATUS = 147
AUTOPILOT_VERSION = 148
HOME_POSITION = 242
EXTENDED_SYS_STATE = 245
PROTOCOL_VERSION = 300
ODOMETRY = 331

# MAV_CMD_REQUEST_MESSAGE: answered by the autopilot and by the camera component.
CMD_REQUEST_MESSAGE = 512


class MavResult(IntEnum):
    """MAV_RESULT values for COMMAND_ACK."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5


class Severity(IntEnum):
    """MAV_SEVERITY values for STATUSTEXT."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6


class LandedState(IntEnum):
    """MAV_LANDED_STATE values for EXTENDED_SYS_STATE."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4
