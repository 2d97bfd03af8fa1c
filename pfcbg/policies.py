"""Reference policies for a fair comparison: per-state elimination, random, hand-coded oracle."""

from collections.abc import Hashable
from dataclasses import dataclass

from pfcbg.actions import Action
from pfcbg.errors import LearnerError
from pfcbg.learner import (
    Measures,
    TableLearner,
    Transition,
    UpdateTerms,
    argmax_set,
    check_signal,
    greedy_choice,
)
from pfcbg.measures import ObstacleMeasures
from pfcbg.rewards import Reward, RewardSignal
from pfcbg.states import Task, correct_actions

# Scores of the elimination table E(s, a).
KEPT = 1.0  # the action made the reward rise the last time it was taken here
UNTRIED = 0.0  # never taken here (or the reward did not change)
ELIMINATED = -1.0  # the action made the reward drop the last time it was taken here


@dataclass(frozen=True, slots=True)
class EliminationConfig:
    signal: RewardSignal = RewardSignal.CONTINUOUS

    def __post_init__(self) -> None:
        check_signal("EliminationConfig", self.signal)


class EliminationPolicy(TableLearner[EliminationConfig]):
    """Per state: keep an action while r(t+1) - r(t) > 0, eliminate it when < 0, try others.

    The choice is greedy on E (kept > untried > eliminated) with the seeded tie-break,
    so when every allowed action is eliminated the choice is uniform among them
    until one makes the reward rise again. No values, no bootstrapping.
    """

    config_type = EliminationConfig
    action_table_names = ("E",)

    def __init__(self, name: str, task: Task | None, seed: int, config: EliminationConfig) -> None:
        super().__init__(name, task, seed, config)
        self.E = self._action_tables["E"]

    def _choose(
        self, state: Hashable, allowed: tuple[Action, ...], measures: Measures | None
    ) -> Action:
        return greedy_choice(self.E.get(state, {}), allowed, self.rng)

    def _best(
        self, state: Hashable, allowed: tuple[Action, ...], measures: Measures | None
    ) -> frozenset[Action]:
        return argmax_set(self.E.get(state, {}), allowed)

    def _update(self, t: Transition, prev: Reward) -> UpdateTerms:
        _, dr = self.signal_pair(t, prev, self.config.signal)
        if dr > 0.0:
            self.row("E", t.state)[t.action] = KEPT
        elif dr < 0.0:
            self.row("E", t.state)[t.action] = ELIMINATED
        return {"dr": dr}


@dataclass(frozen=True, slots=True)
class RandomConfig:
    """The random policy has no parameters."""


class RandomPolicy(TableLearner[RandomConfig]):
    """A uniformly random allowed action (``rng.randrange``); learns nothing."""

    config_type = RandomConfig

    def _choose(
        self, state: Hashable, allowed: tuple[Action, ...], measures: Measures | None
    ) -> Action:
        return allowed[self.rng.randrange(len(allowed))]

    def _best(
        self, state: Hashable, allowed: tuple[Action, ...], measures: Measures | None
    ) -> frozenset[Action]:
        return frozenset(allowed)

    def _update(self, t: Transition, prev: Reward) -> None:
        pass


@dataclass(frozen=True, slots=True)
class OracleConfig:
    """The oracle has no parameters."""


class OraclePolicy(TableLearner[OracleConfig]):
    """The spec's hand-coded policy: a correct action (``pfcbg.states.correct_actions``).

    It needs the learner's task and the observation's measures (``choose(...,
    measures=m)``). Among several correct actions (window s3, s5, s7, s9) and in
    states with none (search s13, goal) it picks with the seeded tie-break among
    the correct ones, resp. all allowed ones. Learns nothing.
    """

    config_type = OracleConfig

    def _correct(
        self, state: Hashable, allowed: tuple[Action, ...], measures: Measures | None
    ) -> list[Action]:
        if self.task is None:
            raise LearnerError("the oracle needs a task")
        if measures is None:
            raise LearnerError(
                "the oracle needs the observation's measures: choose(..., measures=m)"
            )
        image = measures.image if isinstance(measures, ObstacleMeasures) else measures
        good = correct_actions(self.task, state, image)  # type: ignore[arg-type]
        return [a for a in allowed if a in good] or list(allowed)

    def _choose(
        self, state: Hashable, allowed: tuple[Action, ...], measures: Measures | None
    ) -> Action:
        acts = self._correct(state, allowed, measures)
        return acts[0] if len(acts) == 1 else acts[self.rng.randrange(len(acts))]

    def _best(
        self, state: Hashable, allowed: tuple[Action, ...], measures: Measures | None
    ) -> frozenset[Action]:
        return frozenset(self._correct(state, allowed, measures))

    def _update(self, t: Transition, prev: Reward) -> None:
        pass
