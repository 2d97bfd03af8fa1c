"""Trials until the correct action, per state, from a run's decision log (the paper's
"In every state, the UAV can learn the correct policy within three trials").

A *trial* of a state is one decision made in it (a visit where the learner chose an
action), counted over the whole run: the learner keeps learning across episodes. The
correct actions are the spec's table for that observation (the log's ``correct``; the
door's s8 depends on which side is cut); a state with none (search, s13) is not scored.

- *found at* trial k: the first trial whose chosen action was correct;
- *learned after* k trials: from trial k + 1 on, the learner's greedy set (logged before
  each choice) held correct actions only, at every later trial of the run. 0 means the
  greedy choice was right at the first trial already (a tie of correct actions only);
  None means the last trial's greedy set still held a wrong action (not learned yet).

The learned count needs at least one trial after it to be seen; a state learned after its
last trial shows as not learned. Episodes that start in the goal have no trial at all.
"""

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

PAPER_TRIALS = 3  # "within three trials" (paper, "The UAV Flying Through Window Task")


@dataclass(frozen=True, slots=True)
class StateTrials:
    state: str
    trials: int  # decisions made in the state over the run
    found_at: int | None  # 1-based trial of the first correct choice (None: never)
    learned_after: int | None  # trials after which the greedy set stayed correct (None: not)
    correct: tuple[str, ...]  # the correct actions seen for the state (union over visits)


@dataclass(frozen=True, slots=True)
class TrialsSummary:
    """The scored states of one run, and how many of them met the paper's three trials."""

    states: tuple[StateTrials, ...]
    unscored: Mapping[str, int]  # state -> trials, for states with no correct action

    @property
    def scored(self) -> int:
        return len(self.states)

    def found_within(self, k: int = PAPER_TRIALS) -> int:
        return sum(1 for s in self.states if s.found_at is not None and s.found_at <= k)

    def learned_within(self, k: int = PAPER_TRIALS) -> int:
        return sum(1 for s in self.states if s.learned_after is not None and s.learned_after <= k)

    def worst_found_at(self) -> int | None:
        """The largest 'found at' over the states (None if some state never found it)."""
        found = [s.found_at for s in self.states]
        return None if not found or None in found else max(f for f in found if f is not None)


def state_trials(decisions: Iterable[Mapping[str, Any]]) -> TrialsSummary:
    """The per-state trial counts of a run's ``decision`` records, in the order flown."""
    visits: dict[str, list[Mapping[str, Any]]] = {}
    for record in decisions:
        if record.get("kind", "decision") == "decision":
            visits.setdefault(str(record["state"]), []).append(record)
    scored: list[StateTrials] = []
    unscored: dict[str, int] = {}
    for state, trials in visits.items():
        correct_sets = [set(t["correct"]) for t in trials]
        if not any(correct_sets):
            unscored[state] = len(trials)
            continue
        found_at = next(
            (
                k
                for k, (t, c) in enumerate(zip(trials, correct_sets, strict=True), 1)
                if t["action"] in c
            ),
            None,
        )
        greedy_ok = [
            bool(t["greedy"]) and set(t["greedy"]) <= c
            for t, c in zip(trials, correct_sets, strict=True)
        ]
        learned_after: int | None = None
        if greedy_ok[-1]:
            first_of_last_run = len(greedy_ok)
            while first_of_last_run > 0 and greedy_ok[first_of_last_run - 1]:
                first_of_last_run -= 1
            learned_after = first_of_last_run  # trials before the unbroken correct stretch
        union = set().union(*correct_sets)
        scored.append(
            StateTrials(
                state,
                len(trials),
                found_at,
                learned_after,
                tuple(sorted(union)),
            )
        )
    scored.sort(key=lambda s: _state_order(s.state))
    return TrialsSummary(tuple(scored), dict(sorted(unscored.items())))


def _state_order(name: str) -> tuple[int, str]:
    digits = "".join(ch for ch in name if ch.isdigit())
    return (int(digits) if digits else 10_000, name)


def table_lines(summary: TrialsSummary, k: int = PAPER_TRIALS) -> list[str]:
    """The per-state table, for printing."""
    lines = [
        f"  {'state':6s} {'correct':12s} {'trials':>6s} {'found at':>9s} {'learned after':>14s}"
    ]
    for s in summary.states:
        found = "never" if s.found_at is None else str(s.found_at)
        learned = "not yet" if s.learned_after is None else str(s.learned_after)
        mark = "" if s.found_at is not None and s.found_at <= k else f"  (> {k})"
        lines.append(
            f"  {s.state:6s} {','.join(s.correct):12s} {s.trials:6d} {found:>9s}"
            f" {learned:>14s}{mark}"
        )
    for state, n in summary.unscored.items():
        lines.append(f"  {state:6s} {'(search)':12s} {n:6d} {'not scored':>9s}")
    return lines


def summary_line(summary: TrialsSummary, k: int = PAPER_TRIALS) -> str:
    n = summary.scored
    worst = summary.worst_found_at()
    return (
        f"correct action found within {k} trials in {summary.found_within(k)} of {n} states"
        f" (worst: {'never' if worst is None else worst}), greedy choice learned within {k}"
        f" in {summary.learned_within(k)} of {n}"
    )


def trials_record(summary: TrialsSummary) -> dict[str, Any]:
    """The summary as JSON (for the demo's demo.json)."""
    return {
        "states": [
            {
                "state": s.state,
                "correct": list(s.correct),
                "trials": s.trials,
                "found_at": s.found_at,
                "learned_after": s.learned_after,
            }
            for s in summary.states
        ],
        "unscored": dict(summary.unscored),
        "found_within_3": summary.found_within(),
        "learned_within_3": summary.learned_within(),
    }


__all__: Sequence[str] = (
    "PAPER_TRIALS",
    "StateTrials",
    "TrialsSummary",
    "state_trials",
    "summary_line",
    "table_lines",
    "trials_record",
)
