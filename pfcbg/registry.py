"""All decision policies by name: ``make_learner(name, task=..., seed=..., config=...)``.

A name is a learner class with a default config; the variants of one class differ
only in their default config (``default_config(name)``), so a caller may pass any
config of that class to any of its names.
"""

from dataclasses import dataclass

from pfcbg.baselines import ActorCriticConfig, ActorCriticLearner, QLearner, QLearningConfig
from pfcbg.errors import LearnerConfigError
from pfcbg.learner import Learner
from pfcbg.pfc_bg import PfcbgConfig, PfcbgLearner, RelativeCriticPfcbgLearner
from pfcbg.policies import (
    EliminationConfig,
    EliminationPolicy,
    OracleConfig,
    OraclePolicy,
    RandomConfig,
    RandomPolicy,
)
from pfcbg.rewards import RewardSignal
from pfcbg.states import Task

_CONT = RewardSignal.CONTINUOUS

LearnerConfig = (
    PfcbgConfig
    | QLearningConfig
    | ActorCriticConfig
    | EliminationConfig
    | RandomConfig
    | OracleConfig
)


@dataclass(frozen=True, slots=True)
class _Entry:
    cls: type[Learner[LearnerConfig]]
    config: LearnerConfig
    summary: str


_REGISTRY: dict[str, _Entry] = {
    "pfcbg": _Entry(PfcbgLearner, PfcbgConfig(), "PFC-BG, Eqs. 5-10 (greedy, working memory)"),
    "pfcbg-no-wm": _Entry(
        PfcbgLearner, PfcbgConfig(working_memory=False), "PFC-BG without working memory"
    ),
    "pfcbg-relative-critic": _Entry(
        RelativeCriticPfcbgLearner,
        PfcbgConfig(alpha=0.1),
        "PFC-BG with its critic on r(t+1) - r(t) (not the paper's: issue 11's stretch)",
    ),
    "q-learning": _Entry(QLearner, QLearningConfig(), "Q-learning (Eq. 16) on R_b"),
    "q-learning-continuous": _Entry(
        QLearner, QLearningConfig(signal=_CONT), "Q-learning on the continuous reward r"
    ),
    "q-learning-relative": _Entry(
        QLearner, QLearningConfig(signal=_CONT, relative=True), "Q-learning on r(t+1) - r(t)"
    ),
    "actor-critic": _Entry(
        ActorCriticLearner, ActorCriticConfig(), "actor-critic (Eqs. 1-4), softmax, on R_b"
    ),
    "actor-critic-continuous": _Entry(
        ActorCriticLearner, ActorCriticConfig(signal=_CONT), "actor-critic on r"
    ),
    "actor-critic-relative": _Entry(
        ActorCriticLearner,
        ActorCriticConfig(signal=_CONT, relative=True),
        "actor-critic on r(t+1) - r(t)",
    ),
    "elimination": _Entry(
        EliminationPolicy, EliminationConfig(), "per-state elimination on sign(r(t+1) - r(t))"
    ),
    "random": _Entry(RandomPolicy, RandomConfig(), "uniformly random allowed action"),
    "oracle": _Entry(OraclePolicy, OracleConfig(), "the spec's hand-coded correct actions"),
}


def available_learners() -> tuple[str, ...]:
    return tuple(_REGISTRY)


def describe_learner(name: str) -> str:
    return _entry(name).summary


def default_config(name: str) -> LearnerConfig:
    return _entry(name).config


def _entry(name: str) -> _Entry:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise LearnerConfigError(
            f"unknown learner {name!r}; available: {', '.join(_REGISTRY)}"
        ) from None


def make_learner(
    name: str, task: Task | None = None, seed: int = 0, config: LearnerConfig | None = None
) -> Learner[LearnerConfig]:
    """A fresh learner ``name`` for ``task`` (None: pass ``allowed`` to every choose)."""
    entry = _entry(name)
    cfg = entry.config if config is None else config
    if not isinstance(cfg, type(entry.config)):
        raise LearnerConfigError(
            f"{name} takes a {type(entry.config).__name__}, got {type(cfg).__name__}"
        )
    return entry.cls(name, task, seed, cfg)
