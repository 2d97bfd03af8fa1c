"""The PFC-BG learner (paper Eqs. 5-10): an actor-critic whose actor learns from the
change of the continuous reward, r(t+1) - r(t), with r(t) kept in working memory.

Tables: V(s) (ventral striatum, critic) and P(s, a) (dorsal striatum, actor), both 0
when first seen. On a transition (s, a, r(t+1), s'):

    delta_v = r(t+1)        + gamma V(s') - V(s)      (Eq. 6)
    delta_p = r(t+1) - r(t) + gamma V(s') - V(s)      (Eq. 7)
    P(s, a) <- P(s, a) + beta  delta_p                (Eq. 8)
    V(s)    <- V(s)    + alpha delta_v                (Eq. 9)

both deltas computed from the values before the update, V(s') = 0 when s' is
terminal. The choice is greedy on P (epsilon = 0, Eq. 10), ties broken by the
seeded rule of ``pfcbg.learner``. Without working memory (``working_memory=False``)
the actor learns from delta_v instead: the traditional actor-critic update of
Eqs. 3-4 with a greedy choice.

``RelativeCriticPfcbgLearner`` (issue 11's stretch, not the paper) trains the critic on
the same signal as the actor, so that Eq. 7 is one TD error of one reward:

    delta_v = delta_p = r(t+1) - r(t) + gamma V(s') - V(s)

In the paper's model V is the return of r (Eq. 6), hundreds of units a step, while the
actor's signal r(t+1) - r(t) is a few: a critic that moves swamps it (docs/study/). The
return of r(t+1) - r(t) telescopes (gamma = 1) to r at the episode's end minus r(t), so
this critic stays within the reward's range and delta_p becomes an advantage: how much
more the step improved r than the state's steps usually do.
"""

from collections.abc import Hashable
from dataclasses import dataclass

from pfcbg.actions import Action
from pfcbg.critic_actor import CriticActorLearner
from pfcbg.errors import LearnerConfigError
from pfcbg.learner import (
    Measures,
    Transition,
    UpdateTerms,
    check_bool,
    check_real,
    check_signal,
    greedy_choice,
)
from pfcbg.rewards import Reward, RewardSignal
from pfcbg.states import Task


@dataclass(frozen=True, slots=True)
class PfcbgConfig:
    """Hyperparameters (the paper gives none for alpha, beta, gamma: docs/learners.md)."""

    # alpha: step of V (Eq. 9). Small on purpose: the bootstrap terms gamma V(s') - V(s)
    # of delta_p grow with V and swamp r(t+1) - r(t) (a few units per step against
    # R_b of hundreds); measured on the toy problem in docs/learners.md.
    alpha: float = 0.0001
    beta: float = 0.1  # step of P (Eq. 8); P starts at 0, so the greedy choice ignores it
    gamma: float = 1.0  # scale factor of Eqs. 6-7; 1 cancels (gamma - 1) V(s) in a self-loop
    signal: RewardSignal = RewardSignal.CONTINUOUS
    working_memory: bool = True  # False: delta_p = delta_v (the ablation)

    def __post_init__(self) -> None:
        check_real("PfcbgConfig", "alpha", self.alpha, 0.0, 1.0, lo_open=True)
        check_real("PfcbgConfig", "beta", self.beta, 0.0, 1.0, lo_open=True)
        check_real("PfcbgConfig", "gamma", self.gamma, 0.0, 1.0)
        check_signal("PfcbgConfig", self.signal)
        check_bool("PfcbgConfig", "working_memory", self.working_memory)


class PfcbgLearner(CriticActorLearner[PfcbgConfig]):
    config_type = PfcbgConfig

    def __init__(self, name: str, task: Task | None, seed: int, config: PfcbgConfig) -> None:
        super().__init__(name, task, seed, config)
        self.last_delta_v = 0.0  # of the latest learn(), for inspection
        self.last_delta_p = 0.0

    def _choose(
        self, state: Hashable, allowed: tuple[Action, ...], measures: Measures | None
    ) -> Action:
        return greedy_choice(self.P.get(state, {}), allowed, self.rng)

    def _update(self, t: Transition, prev: Reward) -> UpdateTerms:
        c = self.config
        r_next, dr = self.signal_pair(t, prev, c.signal)
        v_s, v_next = self.values(t)
        boot = c.gamma * v_next - v_s
        delta_v = r_next + boot  # Eq. 6
        delta_p = (dr + boot) if c.working_memory else delta_v  # Eq. 7 (or the ablation)
        self.write(t, c.beta * delta_p, c.alpha * delta_v)  # Eqs. 8 and 9
        self.last_delta_v, self.last_delta_p = delta_v, delta_p
        return {
            "r_next": r_next,  # r(t+1) of the configured signal
            "r_prev": prev.signal(c.signal),  # r(t), from working memory
            "v_s": v_s,  # V(s) before the update
            "v_next": v_next,  # V(s'), 0 when s' is terminal
            "delta_v": delta_v,
            "delta_p": delta_p,
        }


class RelativeCriticPfcbgLearner(PfcbgLearner):
    """PFC-BG with its critic on r(t+1) - r(t) (the module's docstring); needs the
    working memory, which holds r(t)."""

    def __init__(self, name: str, task: Task | None, seed: int, config: PfcbgConfig) -> None:
        if not config.working_memory:
            raise LearnerConfigError(
                f"{name}: the critic learns from r(t+1) - r(t), which needs working_memory"
            )
        super().__init__(name, task, seed, config)

    def _update(self, t: Transition, prev: Reward) -> UpdateTerms:
        c = self.config
        r_next, dr = self.signal_pair(t, prev, c.signal)
        v_s, v_next = self.values(t)
        delta = dr + c.gamma * v_next - v_s  # Eq. 7, and the critic's TD error too
        self.write(t, c.beta * delta, c.alpha * delta)  # Eqs. 8 and 9 on one delta
        self.last_delta_v = self.last_delta_p = delta
        return {
            "r_next": r_next,
            "r_prev": prev.signal(c.signal),
            "v_s": v_s,
            "v_next": v_next,
            "delta_v": delta,
            "delta_p": delta,
        }
