"""The paper's baselines: Q-learning (Eq. 16) and the traditional actor-critic (Eqs. 1-4).

Both learn from the basic reward R_b by default (``signal=BASIC``: the discrete
reward of the traditional algorithms) or from the continuous reward
(``signal=CONTINUOUS``); with ``relative=True`` the reward they learn from is
r(t+1) - r(t) of that signal instead of r(t+1) (the variants that see the same
information as PFC-BG's actor).
"""

from collections.abc import Hashable
from dataclasses import dataclass

from pfcbg.actions import Action
from pfcbg.critic_actor import CriticActorLearner
from pfcbg.learner import (
    Measures,
    TableLearner,
    Transition,
    UpdateTerms,
    argmax_set,
    check_bool,
    check_real,
    check_signal,
    finite_or_raise,
    greedy_choice,
    sample_index,
)
from pfcbg.rewards import Reward, RewardSignal
from pfcbg.states import Task


@dataclass(frozen=True, slots=True)
class QLearningConfig:
    alpha: float = 0.1  # step size of Eq. 16
    gamma: float = 0.9  # discount of Eq. 16
    epsilon: float = 0.1  # probability of a uniformly random action (epsilon-greedy)
    signal: RewardSignal = RewardSignal.BASIC
    relative: bool = False  # learn from r(t+1) - r(t)

    def __post_init__(self) -> None:
        check_real("QLearningConfig", "alpha", self.alpha, 0.0, 1.0, lo_open=True)
        check_real("QLearningConfig", "gamma", self.gamma, 0.0, 1.0)
        check_real("QLearningConfig", "epsilon", self.epsilon, 0.0, 1.0)
        check_signal("QLearningConfig", self.signal)
        check_bool("QLearningConfig", "relative", self.relative)


class QLearner(TableLearner[QLearningConfig]):
    """Q(s, a) <- Q(s, a) + alpha (r + gamma max_a' Q(s', a') - Q(s, a))   (Eq. 16).

    The max runs over the actions allowed in s' (from the task), or over the
    actions already in Q(s', .) when the learner has no task; it is 0 when s' is
    terminal. Choice: with probability epsilon a uniformly random allowed action,
    else greedy on Q (seeded tie-break); one ``rng.random()`` per choice.
    """

    config_type = QLearningConfig
    action_table_names = ("Q",)

    def __init__(self, name: str, task: Task | None, seed: int, config: QLearningConfig) -> None:
        super().__init__(name, task, seed, config)
        self.Q = self._action_tables["Q"]

    def _choose(
        self, state: Hashable, allowed: tuple[Action, ...], measures: Measures | None
    ) -> Action:
        if self.rng.random() < self.config.epsilon:
            return allowed[self.rng.randrange(len(allowed))]
        return greedy_choice(self.Q.get(state, {}), allowed, self.rng)

    def _best(
        self, state: Hashable, allowed: tuple[Action, ...], measures: Measures | None
    ) -> frozenset[Action]:
        return argmax_set(self.Q.get(state, {}), allowed)

    def _max_next(self, t: Transition) -> float:
        if t.done:
            return 0.0
        row = self.Q.get(t.next_state, {})
        if self.task is not None:
            return max(row.get(a, 0.0) for a in self.allowed(t.next_state, None))
        return max(row.values(), default=0.0)

    def _update(self, t: Transition, prev: Reward) -> UpdateTerms:
        c = self.config
        r_next, dr = self.signal_pair(t, prev, c.signal)
        r = dr if c.relative else r_next
        row = self.row("Q", t.state)
        q = row.get(t.action, 0.0)
        max_next = self._max_next(t)
        td_error = r + c.gamma * max_next - q
        row[t.action] = finite_or_raise(q + c.alpha * td_error, "Q(s, a)")
        return {"r": r, "max_q_next": max_next, "td_error": td_error}


@dataclass(frozen=True, slots=True)
class ActorCriticConfig:
    alpha: float = 0.1  # step of V (Eq. 4)
    beta: float = 0.1  # step of P (Eq. 3)
    gamma: float = 0.9  # the scale factor of Eq. 1
    temperature: float = 1.0  # of the Gibbs softmax; Eq. 2 is temperature 1
    signal: RewardSignal = RewardSignal.BASIC
    relative: bool = False  # learn from r(t+1) - r(t)

    def __post_init__(self) -> None:
        check_real("ActorCriticConfig", "alpha", self.alpha, 0.0, 1.0, lo_open=True)
        check_real("ActorCriticConfig", "beta", self.beta, 0.0, 1.0, lo_open=True)
        check_real("ActorCriticConfig", "gamma", self.gamma, 0.0, 1.0)
        check_real("ActorCriticConfig", "temperature", self.temperature, 0.0, 1e6, lo_open=True)
        check_signal("ActorCriticConfig", self.signal)
        check_bool("ActorCriticConfig", "relative", self.relative)


class ActorCriticLearner(CriticActorLearner[ActorCriticConfig]):
    """delta = r + gamma V(s') - V(s) (Eq. 1); P(s, a) += beta delta (Eq. 3);
    V(s) += alpha delta (Eq. 4); the action is drawn from the Gibbs softmax of
    P(s, .) / temperature (Eq. 2), one ``rng.random()`` per choice."""

    config_type = ActorCriticConfig

    @property
    def temperature(self) -> float:
        return self.config.temperature

    def _choose(
        self, state: Hashable, allowed: tuple[Action, ...], measures: Measures | None
    ) -> Action:
        return allowed[sample_index(self.gibbs(state, allowed), self.rng)]

    def _update(self, t: Transition, prev: Reward) -> UpdateTerms:
        c = self.config
        r_next, dr = self.signal_pair(t, prev, c.signal)
        r = dr if c.relative else r_next
        v_s, v_next = self.values(t)
        delta = r + c.gamma * v_next - v_s  # Eq. 1
        self.write(t, c.beta * delta, c.alpha * delta)  # Eqs. 3 and 4
        return {"r": r, "v_s": v_s, "v_next": v_next, "delta": delta}
