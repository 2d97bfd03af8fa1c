"""The sim_camera package's error hierarchy."""


class SimCameraError(Exception):
    """Base of every error raised by the sim_camera package."""


class SceneError(SimCameraError, ValueError):
    """A scene description was malformed or inconsistent; the message names the field."""


class CameraError(SimCameraError, ValueError):
    """A camera, stereo rig or pose was invalid (non-positive size, NaN, ...)."""


class StreamError(SimCameraError):
    """The camera stream could not start, or a request to it failed."""
