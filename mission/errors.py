"""The mission package's error hierarchy."""


class MissionError(Exception):
    """Base of every error raised by the mission package."""


class VisionError(MissionError, ValueError):
    """The vision pipeline was given an image or a configuration it cannot use."""
