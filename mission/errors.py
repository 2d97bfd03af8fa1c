"""The mission package's error hierarchy."""


class MissionError(Exception):
    """Base of every error raised by the mission package."""


class VisionError(MissionError, ValueError):
    """The vision pipeline was given an image or a configuration it cannot use."""


class MissionConfigError(MissionError, ValueError):
    """A mission, episode or platform configuration (or an argument) is invalid."""


class PlatformError(MissionError):
    """The vehicle or its camera did not do what the mission asked (refused, disconnected)."""


class PlatformTimeout(PlatformError, TimeoutError):
    """The vehicle or its camera did not answer within the time allowed."""
