"""The names of the camera seam, spelt once for both of its sides.

The serving side is the SITL's camera (``aircraft.sitl``: the MAVLink camera component and
the scene camera's ``sim_camera.stream`` HTTP server); the reading side is the mission
(``mission.mavsdk_platform``, ``mission.frame_source``), which also flies a real PX4 and so
imports this module and nothing else of sim_camera. Plain constants, no imports.
"""

# MAVLink: the camera is its own component (MAV_COMP_ID_CAMERA) on the vehicle's system.
CAMERA_COMPONENT_ID = 100

# The read-only parameter (REAL32, metres: left to right camera along body y) in which a
# stereo vehicle publishes its baseline; VIDEO_STREAM_INFORMATION has no field for it.
STEREO_BASELINE_PARAM = "CAM_STEREO_B_M"

# A stereo camera announces two video streams by these names (VIDEO_STREAM_INFORMATION
# stream_id 1 and 2).
LEFT_STREAM_NAME = "left"
RIGHT_STREAM_NAME = "right"

# The HTTP camera stream (sim_camera.stream): paths, query parameters, header, /info keys.
MJPEG_PATH = "/stream.mjpg"
FRAME_PATH = "/frame.jpg"
INFO_PATH = "/info"
AT_OR_AFTER_QUERY = "at_or_after_s"  # simulated seconds: the first frame taken at or after
TIMEOUT_QUERY = "timeout_s"  # wall seconds the server waits for that frame
SIM_TIME_HEADER = "X-Sim-Time-S"  # the simulated time (s) the frame was taken at
FRAME_INDEX_HEADER = "X-Frame-Index"
INFO_LATEST_SIM_TIME_KEY = "latest_sim_time_s"
INFO_STREAM_URL_KEY = "stream_url"
