"""What a learner with a critic V(s) and an actor P(s, a) is, whatever its update rule.

PFC-BG (``pfcbg.pfc_bg``) and the traditional actor-critic (``pfcbg.baselines``) share
the two tables (both 0 when first seen), the greedy set of P, the Gibbs probabilities
of P (Eq. 2) and the way one step writes P(s, a) and V(s): both new values computed
from the ones before the update, then stored. They differ in their deltas and in how
they choose.
"""

from collections.abc import Hashable, Sequence

from pfcbg.actions import Action
from pfcbg.learner import (
    ConfigT,
    Measures,
    TableLearner,
    Transition,
    argmax_set,
    finite_or_raise,
    softmax,
)
from pfcbg.states import Task


class CriticActorLearner(TableLearner[ConfigT]):
    """V(s) (the critic; the paper's ventral striatum) and P(s, a) (the actor; dorsal)."""

    state_table_names = ("V",)
    action_table_names = ("P",)

    def __init__(self, name: str, task: Task | None, seed: int, config: ConfigT) -> None:
        super().__init__(name, task, seed, config)
        self.V = self._state_tables["V"]
        self.P = self._action_tables["P"]

    @property
    def temperature(self) -> float:
        """Of the Gibbs softmax of P; Eq. 2 is temperature 1."""
        return 1.0

    def gibbs(self, state: Hashable, acts: Sequence[Action]) -> list[float]:
        """softmax(P(state, a) / temperature) over ``acts``, in their order."""
        row = self.P.get(state, {})
        return softmax([row.get(a, 0.0) for a in acts], self.temperature)

    def action_probabilities(
        self, state: Hashable, allowed: Sequence[Action] | None = None
    ) -> dict[Action, float]:
        """The Gibbs softmax of P over ``allowed`` (Eq. 2)."""
        acts = self.allowed(state, allowed)
        return dict(zip(acts, self.gibbs(state, acts), strict=True))

    def _best(
        self, state: Hashable, allowed: tuple[Action, ...], measures: Measures | None
    ) -> frozenset[Action]:
        return argmax_set(self.P.get(state, {}), allowed)

    def values(self, t: Transition) -> tuple[float, float]:
        """(V(s), V(s')) before the update; V(s') = 0 when s' is terminal."""
        return self.V.get(t.state, 0.0), 0.0 if t.done else self.V.get(t.next_state, 0.0)

    def write(self, t: Transition, p_step: float, v_step: float) -> None:
        """P(s, a) += ``p_step`` and V(s) += ``v_step`` (step size times delta, each)."""
        row = self.row("P", t.state)
        p_new = finite_or_raise(row.get(t.action, 0.0) + p_step, "P(s, a)")
        v_new = finite_or_raise(self.V.get(t.state, 0.0) + v_step, "V(s)")
        row[t.action] = p_new
        self.V[t.state] = v_new
