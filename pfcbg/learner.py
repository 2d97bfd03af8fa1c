"""The one interface every decision policy shares, and the machinery they have in common.

How the mission loop drives a learner (one episode)::

    s, m = observe()                          # discrete state and its measures
    r = task_reward(task, m, state=s)         # a Reward: both signals of this observation
    learner.reset_episode(r)                  # clear working memory, seed it with r(0)
    while not is_goal(s):
        a = learner.choose(s, allowed_actions(task, s), measures=m)
        s2, m2 = act_and_observe(a)
        r2 = task_reward(task, m2, state=s2)
        learner.learn(Transition(s, a, r2, s2, done=<s2 terminal>))
        s, m = s2, m2

Working memory (the paper's PFC, Eq. 7) lives in the learner: it holds the
reward r(t) of the latest observation. ``reset_episode(first_reward)`` clears it
and seeds it with the first observation's reward; every ``learn`` then reads
r(t) from it (unless the transition carries ``prev_reward`` explicitly) and
stores r(t+1) in it. Learners that do not need r(t) keep it all the same, so
that every learner is driven the same way.

States are any hashable value (the task enums of ``pfcbg.states`` in the
mission). ``allowed`` defaults to ``pfcbg.states.allowed_actions(task, state)``
when the learner was made for a task.

Greedy tie-break (documented, seeded): among the allowed actions whose
preference equals the maximum exactly, the learner picks
``ties[rng.randrange(len(ties))]`` with ``ties`` in the order of ``allowed``
and ``rng`` its own ``random.Random(seed)``; with a single maximum no random
number is drawn. A fresh table is all ties, so a state's first choice is
uniformly random and reproducible from the seed.

After each ``learn``, ``learner.last_update`` (an ``UpdateReport``) says what it did:
the learner's own named terms (PFC-BG's delta_v and delta_p, Q-learning's TD error)
and every table entry it wrote, before and after. Making the report reads the tables
and draws no random number: learning is the same with or without anyone reading it.
"""

import math
import random
from abc import ABC, abstractmethod
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass
from typing import ClassVar, Generic, TypeVar

from pfcbg.actions import Action
from pfcbg.errors import LearnerConfigError, LearnerError, RewardError
from pfcbg.measures import ImageMeasures, ObstacleMeasures
from pfcbg.rewards import Reward, RewardSignal
from pfcbg.states import Task, allowed_actions

Measures = ImageMeasures | ObstacleMeasures
StateTables = dict[str, dict[Hashable, float]]  # table name -> state -> value
ActionTables = dict[str, dict[Hashable, dict[Action, float]]]  # name -> state -> action -> value
# random.Random.getstate(): (version, the generator's internal words, gauss_next)
RngState = tuple[int, tuple[int, ...], float | None]
# a learner's config type; covariant, so that Learner[object] is "any learner"
ConfigT = TypeVar("ConfigT", covariant=True)


@dataclass(frozen=True, slots=True)
class Transition:
    """One decision step: in ``state`` the learner took ``action`` and then observed
    ``next_state`` with reward r(t+1) = ``reward``.

    ``done`` means ``next_state`` is terminal: nothing is bootstrapped from it (V(s')
    and max Q(s', .) count as 0). Pass it for the goal only. End a crash, a loss or a
    timeout with ``done=False`` (then ``reset_episode``): every non-goal reward is
    negative, so V(s) < 0, and a terminal failure would get delta_p = r(t+1) - r(t)
    - V(s) > 0, reinforcing the action that failed (docs/learners.md).
    ``prev_reward`` is r(t); leave it ``None`` to use the learner's working memory.
    """

    state: Hashable
    action: Action
    reward: Reward
    next_state: Hashable
    done: bool = False
    prev_reward: Reward | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.state, Hashable) or not isinstance(self.next_state, Hashable):
            raise LearnerError(f"states must be hashable, got {self.state!r}, {self.next_state!r}")
        if not isinstance(self.action, Action):
            raise LearnerError(f"a transition's action must be an Action, got {self.action!r}")
        if not isinstance(self.reward, Reward):
            raise RewardError(f"a transition's reward must be a Reward, got {self.reward!r}")
        if self.prev_reward is not None and not isinstance(self.prev_reward, Reward):
            raise RewardError(f"prev_reward must be a Reward or None, got {self.prev_reward!r}")
        if not isinstance(self.done, bool):
            raise LearnerError(f"done must be a bool, got {self.done!r}")


UpdateTerms = Mapping[str, float]  # what ``_update`` may return: its named terms


@dataclass(frozen=True, slots=True)
class TableChange:
    """One table entry that a ``learn`` wrote: its value before (None: not there yet) and after."""

    table: str  # a name of ``state_table_names`` or ``action_table_names``
    state: Hashable
    action: Action | None  # None for an entry of a state table (V)
    before: float | None
    after: float


@dataclass(frozen=True, slots=True)
class UpdateReport:
    """What the latest ``learn`` did, for logs and inspection (it changes nothing).

    ``terms`` are the learner's own named quantities of that update in the order it gave
    them (PFC-BG: r(t+1), r(t), V(s), V(s'), delta_v, delta_p; Q-learning: its TD error;
    empty for a learner that learns nothing); ``changes`` every table entry whose value
    changed or that was created, in table order.
    """

    terms: tuple[tuple[str, float], ...]
    changes: tuple[TableChange, ...]

    def term(self, name: str) -> float:
        for key, value in self.terms:
            if key == name:
                return value
        raise LearnerError(f"the update has no term {name!r}; it has {[k for k, _ in self.terms]}")


def _snapshot(tables: tuple[StateTables, ActionTables]) -> tuple[StateTables, ActionTables]:
    state_tables, action_tables = tables
    return (
        {n: dict(t) for n, t in state_tables.items()},
        {n: {s: dict(row) for s, row in t.items()} for n, t in action_tables.items()},
    )


def table_changes(
    before: tuple[StateTables, ActionTables], after: tuple[StateTables, ActionTables]
) -> tuple[TableChange, ...]:
    """The entries of ``after`` that differ from (or are missing in) ``before``."""
    changes: list[TableChange] = []
    for name, table in after[0].items():
        old = before[0].get(name, {})
        for s, v in table.items():
            if old.get(s) != v:
                changes.append(TableChange(name, s, None, old.get(s), v))
    for name, atable in after[1].items():
        old_rows = before[1].get(name, {})
        for s, row in atable.items():
            old_row = old_rows.get(s, {})
            for a, v in row.items():
                if old_row.get(a) != v:
                    changes.append(TableChange(name, s, a, old_row.get(a), v))
    return tuple(changes)


# ---- config validation helpers ------------------------------------------------------


def check_real(
    owner: str, name: str, value: object, lo: float, hi: float, lo_open: bool = False
) -> None:
    """Refuse a config number outside [lo, hi] (or (lo, hi] when ``lo_open``) with LearnerConfigError."""
    ok = (
        not isinstance(value, bool)
        and isinstance(value, int | float)
        and math.isfinite(value)
        and (value > lo if lo_open else value >= lo)
        and value <= hi
    )
    if not ok:
        bracket = "(" if lo_open else "["
        raise LearnerConfigError(f"{owner}.{name} must be in {bracket}{lo}, {hi}], got {value!r}")


def check_signal(owner: str, value: object) -> None:
    if not isinstance(value, RewardSignal):
        raise LearnerConfigError(f"{owner}.signal must be a RewardSignal, got {value!r}")


def check_bool(owner: str, name: str, value: object) -> None:
    if not isinstance(value, bool):
        raise LearnerConfigError(f"{owner}.{name} must be a bool, got {value!r}")


# ---- choice helpers (plain floats: cheaper than numpy for 2-4 actions) -------------


def greedy_choice(
    prefs: dict[Action, float], allowed: Sequence[Action], rng: random.Random
) -> Action:
    """argmax over ``allowed`` of ``prefs`` (missing = 0), seeded tie-break (module doc)."""
    best = -math.inf
    ties: list[Action] = []
    for a in allowed:
        v = prefs.get(a, 0.0)
        if v > best:
            best = v
            ties = [a]
        elif v == best:
            ties.append(a)
    return ties[0] if len(ties) == 1 else ties[rng.randrange(len(ties))]


def argmax_set(prefs: dict[Action, float], allowed: Sequence[Action]) -> frozenset[Action]:
    best = max(prefs.get(a, 0.0) for a in allowed)
    return frozenset(a for a in allowed if prefs.get(a, 0.0) == best)


def softmax(values: Sequence[float], temperature: float = 1.0) -> list[float]:
    """Gibbs softmax (Eq. 2), exp(v / T) normalised; shifted by the maximum for stability."""
    top = max(values)
    exps = [math.exp((v - top) / temperature) for v in values]
    total = sum(exps)
    return [e / total for e in exps]


def sample_index(probs: Sequence[float], rng: random.Random) -> int:
    """Index drawn with probabilities ``probs`` using one ``rng.random()``."""
    u = rng.random()
    acc = 0.0
    for i, p in enumerate(probs):
        acc += p
        if u < acc:
            return i
    return len(probs) - 1


def finite_or_raise(value: float, what: str) -> float:
    if not math.isfinite(value):
        raise LearnerError(f"{what} overflowed to {value}; the rewards are out of range")
    return value


# ---- the interface -----------------------------------------------------------------


class Learner(ABC, Generic[ConfigT]):
    """A decision policy: ``choose`` an action in a state, ``learn`` from a transition.

    Subclasses set ``config_type`` and implement ``_choose``, ``_best``, ``_update``
    (which may return its named terms for ``last_update``), ``tables`` and
    ``set_tables``. Everything a learner is (config, tables, working memory, RNG state)
    can be exported and restored (``pfcbg.persistence``); ``last_update`` is not part of
    it (a report of the latest step, for logs).
    """

    config_type: ClassVar[type]
    state_table_names: ClassVar[tuple[str, ...]] = ()
    action_table_names: ClassVar[tuple[str, ...]] = ()

    def __init__(self, name: str, task: Task | None, seed: int, config: ConfigT) -> None:
        if not isinstance(config, self.config_type):
            raise LearnerConfigError(
                f"{name} needs a {self.config_type.__name__}, got {type(config).__name__}"
            )
        if task is not None and not isinstance(task, Task):
            raise LearnerConfigError(f"task must be a Task or None, got {task!r}")
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise LearnerConfigError(f"seed must be an int, got {seed!r}")
        self.name = name
        self.task = task
        self.seed = seed
        self.config = config
        self.rng = random.Random(seed)
        self._memory: Reward | None = None
        self._last_update: UpdateReport | None = None

    # -- working memory
    @property
    def working_memory(self) -> Reward | None:
        """The reward r(t) of the latest observation (None before ``reset_episode``)."""
        return self._memory

    def reset_episode(self, first_reward: Reward | None = None) -> None:
        """Start an episode: clear working memory and seed it with the first observation's reward."""
        if first_reward is not None and not isinstance(first_reward, Reward):
            raise RewardError(f"first_reward must be a Reward, got {first_reward!r}")
        self._memory = first_reward

    # -- acting
    def allowed(self, state: Hashable, allowed: Sequence[Action] | None) -> tuple[Action, ...]:
        if allowed is None:
            if self.task is None:
                raise LearnerError("no allowed actions given and the learner has no task")
            return allowed_actions(self.task, state)  # type: ignore[arg-type]
        acts = tuple(allowed)
        if not acts or not all(isinstance(a, Action) for a in acts):
            raise LearnerError(f"allowed must be a non-empty sequence of Action, got {allowed!r}")
        return acts

    def choose(
        self,
        state: Hashable,
        allowed: Sequence[Action] | None = None,
        measures: Measures | None = None,
    ) -> Action:
        """The action to take in ``state``; ``measures`` are the observation's (oracle only)."""
        return self._choose(state, self.allowed(state, allowed), measures)

    def best_actions(
        self,
        state: Hashable,
        allowed: Sequence[Action] | None = None,
        measures: Measures | None = None,
    ) -> frozenset[Action]:
        """The actions the learner currently prefers most in ``state`` (its greedy set)."""
        return self._best(state, self.allowed(state, allowed), measures)

    # -- learning
    def learn(self, transition: Transition) -> None:
        """Update from one transition, then remember r(t+1) as the new r(t)."""
        if not isinstance(transition, Transition):
            raise LearnerError(f"learn needs a Transition, got {transition!r}")
        prev = transition.prev_reward if transition.prev_reward is not None else self._memory
        if prev is None:
            raise LearnerError(
                f"{self.name}: working memory is empty; call reset_episode(first_reward) "
                "or give the transition's prev_reward"
            )
        before = _snapshot(self.tables())
        terms = self._update(transition, prev)
        self._last_update = UpdateReport(
            tuple((k, float(v)) for k, v in (terms or {}).items()),
            table_changes(before, self.tables()),
        )
        self._memory = transition.reward

    @property
    def last_update(self) -> UpdateReport | None:
        """What the latest ``learn`` did (None before the first); reading it changes nothing."""
        return self._last_update

    def signal_pair(
        self, transition: Transition, prev: Reward, signal: RewardSignal
    ) -> tuple[float, float]:
        """(r(t+1), r(t+1) - r(t)) of the chosen signal."""
        r_next = transition.reward.signal(signal)
        return r_next, r_next - prev.signal(signal)

    # -- for persistence
    def rng_state(self) -> RngState:
        version, internal, gauss = self.rng.getstate()
        return version, tuple(internal), gauss

    def set_rng_state(self, data: RngState) -> None:
        version, internal, gauss = data
        self.rng.setstate((version, tuple(internal), gauss))

    @abstractmethod
    def tables(self) -> tuple[StateTables, ActionTables]:
        """The learner's tables (live references: do not modify)."""

    @abstractmethod
    def set_tables(self, state_tables: StateTables, action_tables: ActionTables) -> None:
        """Replace the learner's tables (names as in ``state/action_table_names``)."""

    @abstractmethod
    def _choose(
        self, state: Hashable, allowed: tuple[Action, ...], measures: Measures | None
    ) -> Action: ...

    @abstractmethod
    def _best(
        self, state: Hashable, allowed: tuple[Action, ...], measures: Measures | None
    ) -> frozenset[Action]: ...

    @abstractmethod
    def _update(self, transition: Transition, prev: Reward) -> UpdateTerms | None:
        """Learn from ``transition`` (r(t) = ``prev``); may return its named terms."""


class TableLearner(Learner[ConfigT]):
    """A learner whose tables are plain dicts named by the class attributes."""

    def __init__(self, name: str, task: Task | None, seed: int, config: ConfigT) -> None:
        super().__init__(name, task, seed, config)
        self._state_tables: StateTables = {n: {} for n in self.state_table_names}
        self._action_tables: ActionTables = {n: {} for n in self.action_table_names}

    def tables(self) -> tuple[StateTables, ActionTables]:
        return self._state_tables, self._action_tables

    def set_tables(self, state_tables: StateTables, action_tables: ActionTables) -> None:
        if set(state_tables) != set(self.state_table_names) or set(action_tables) != set(
            self.action_table_names
        ):
            raise LearnerError(
                f"{self.name} has tables {self.state_table_names + self.action_table_names}, "
                f"got {tuple(state_tables) + tuple(action_tables)}"
            )
        for n in self.state_table_names:
            self._state_tables[n].clear()
            self._state_tables[n].update(state_tables[n])
        for n in self.action_table_names:
            self._action_tables[n].clear()
            for s, row in action_tables[n].items():
                self._action_tables[n][s] = dict(row)

    def row(self, table: str, state: Hashable) -> dict[Action, float]:
        """The (created on first use) action row of ``state`` in ``table``."""
        t = self._action_tables[table]
        r = t.get(state)
        if r is None:
            r = t[state] = {}
        return r
