"""The pfcbg package's error hierarchy."""


class PfcbgError(Exception):
    """Base of every error raised by the pfcbg package."""


class MeasureError(PfcbgError, ValueError):
    """Image measures were inconsistent (box outside the image, NaN, ...)."""


class RewardError(PfcbgError, ValueError):
    """A reward was NaN or infinite."""


class PersistenceError(PfcbgError):
    """A learner file was corrupt, of another schema version, or of another learner."""


class LearnerConfigError(PfcbgError, ValueError):
    """A learner's, reward's or toy problem's configuration (or a learner name) was invalid."""


class LearnerError(PfcbgError, ValueError):
    """A learner was used wrongly (empty working memory, no allowed action, unknown name, ...)."""
