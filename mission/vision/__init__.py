"""OpenCV state recognition for the window, door and obstacle tasks (spec: tasks.md).

Each pipeline sees only pixels (a BGR frame, or a rectified stereo pair with its
calibration) and returns one frozen VisionResult: the paper's discrete state,
its reward category and the image measures pfcbg's rewards take unchanged.
"""

from mission.vision.config import (
    DoorConfig,
    FrameTargetConfig,
    HsvRange,
    ObstacleConfig,
    StereoCalibration,
    WindowConfig,
)
from mission.vision.door import DEFAULT_DOOR_CONFIG, recognise_door
from mission.vision.obstacle import DEFAULT_OBSTACLE_CONFIG, recognise_obstacle
from mission.vision.result import EdgeSegment, VisionResult
from mission.vision.window import DEFAULT_WINDOW_CONFIG, recognise_window

__all__ = [
    "DEFAULT_DOOR_CONFIG",
    "DEFAULT_OBSTACLE_CONFIG",
    "DEFAULT_WINDOW_CONFIG",
    "DoorConfig",
    "EdgeSegment",
    "FrameTargetConfig",
    "HsvRange",
    "ObstacleConfig",
    "StereoCalibration",
    "VisionResult",
    "WindowConfig",
    "recognise_door",
    "recognise_obstacle",
    "recognise_window",
]
