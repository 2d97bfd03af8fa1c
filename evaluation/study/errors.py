"""The errors of the reproduction study (``evaluation.study``): one root, one class a kind."""


class StudyError(Exception):
    """The root of every error the study raises on purpose."""


class StudyConfigError(StudyError):
    """A bad grid: an unknown learner, variant or condition, bad seeds or episode counts."""


class StoreError(StudyError):
    """An unreadable results store, one of another code version, or a run stored twice."""


class BackendError(StudyError):
    """A backend that cannot run the plan: an unreachable Ray address, a worker that failed."""
