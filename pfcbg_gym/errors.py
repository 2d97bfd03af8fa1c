"""Every error of the Gymnasium package is a ``GymEnvError``; its class says what went wrong.

The argument errors are also ``ValueError`` or ``TypeError``, so that code written against
Gymnasium's conventions (which raise those) catches them too.
"""


class GymEnvError(Exception):
    """Anything the environment refused or could not do."""


class EnvArgumentError(GymEnvError, ValueError):
    """A bad argument: an unknown observation or reward type, an action outside the space."""


class EnvTypeError(GymEnvError, TypeError):
    """An argument of the wrong type (a seed that is not an int, an action that is a float)."""


class EnvStateError(GymEnvError):
    """A call out of order: ``step`` before ``reset`` or after the end, or after ``close``."""


class EpisodeStartError(GymEnvError):
    """The take-off of ``reset`` already ended the episode (crash or out of the bounds)."""


class DriverError(GymEnvError):
    """The platform's coroutines could not be run (an in-process coroutine that suspended,
    a MAVSDK event loop that stopped)."""
