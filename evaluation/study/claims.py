"""The paper's claims beside the measured figures, with a plain verdict decided on the
intervals by fixed rules; and the issue's critic question.

Rules (``RULES`` is what the report prints):
- a claim that a fraction reaches a threshold t (``at_least``): **holds** if the interval's
  lower end is >= t; **holds with caveat** if only its upper end reaches t; **does not
  hold** if the whole interval is below t.
- a claim that a learner fails, i.e. a fraction stays at or under t (``at_most``): holds if
  the upper end is <= t; caveat if only the lower end is; does not hold otherwise.
- a claim that A does better than B (``better_paired``): on A's success rate minus B's,
  paired over the seeds both flew (the same scenes), holds if the difference's interval
  lies above 0, caveat if only its estimate does, does not hold otherwise; without two
  shared seeds, ``better`` on the two intervals (holds if A's lies wholly above B's).
- a claim held on fewer than ``MIN_RUNS`` runs is held with caveat.
- the critic *matters* at a setting when PFC-BG's success at a larger alpha minus at the
  grid's smallest alpha (beta, gamma, reward scale the same), paired over at least
  ``MIN_PAIRED`` shared seeds, has an interval without 0; with fewer it is not decided.
- a rival *matches* PFC-BG when their success difference, paired over at least
  ``MIN_PAIRED`` shared seeds, has an interval holding 0, and their intervals of decisions
  in the last episode of the run overlap (``compare``).
The paper's "in every state" is taken as at least ``EVERY`` of the (run, state) pairs, its
"generally" as at least ``GENERALLY``, its "fail" as at most ``FAIL`` of them learned.
"""

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import Enum

from evaluation.study.bootstrap import NO_DATA, Interval
from evaluation.study.metrics import GroupKey, GroupMetrics, success_difference
from pfcbg.pfc_bg import PfcbgConfig

EVERY = 0.9
GENERALLY = 0.75
FAIL = 0.5
OBSTACLE_SUCCESS = 0.9
MIN_RUNS = 5  # fewer runs make too coarse a percentile interval to call a claim held
MIN_PAIRED = 2  # a paired difference over fewer shared seeds has no interval at all

PFCBG = "pfcbg"
BASELINES = ("q-learning", "actor-critic")  # the paper's "traditional" learners
RIVALS = ("elimination", "q-learning-relative", "actor-critic-relative", "pfcbg-no-wm")

RULES = (
    f"A fraction claimed to reach t: **holds** if the interval's lower end is >= t, **holds"
    f' with caveat** if only its upper end is, **does not hold** otherwise. "In every state"'
    f' is t = {EVERY:.2f} of the (run, state) pairs, "generally" t = {GENERALLY:.2f}, and'
    f' "avoids the obstacle" a success rate of t = {OBSTACLE_SUCCESS:.2f}.',
    f'A learner claimed to fail ("no correct action even with at least six trials"): the'
    f" fraction of states learned within six trials at most t = {FAIL:.2f}: holds if the"
    " interval's upper end is <= t, caveat if only its lower end is, does not hold otherwise.",
    "A claimed to do better than B (success rate): on the difference A - B paired over the"
    " seeds both flew (the same scenes), holds if its interval lies above 0, caveat if only"
    " its estimate does, does not hold otherwise (without 2 shared seeds: holds if A's"
    " interval lies wholly above B's; not decided if either side has a single run).",
    f"A claim that would hold on fewer than {MIN_RUNS} runs holds with caveat.",
    "A rival matches PFC-BG when their success difference, paired over the seeds both flew,"
    " has an interval holding 0 and their intervals of decisions in the run's last episode"
    f" overlap; on fewer than {MIN_PAIRED} shared seeds it is not decided.",
    "The critic matters at a setting when PFC-BG's success at a larger alpha minus at the"
    " map's smallest alpha (beta, gamma and reward scale the same), paired over the seeds"
    f" both flew, has an interval without 0; on fewer than {MIN_PAIRED} shared seeds it is"
    " not decided.",
    '"Learned" is the greedy choice correct at every later trial of the run'
    " (evaluation/trials.py); a (run, state) pair visited too few times to tell is left out"
    " of the fraction and counted as undecided.",
)


class Verdict(Enum):
    HOLDS = "holds"
    CAVEAT = "holds with caveat"
    FAILS = "does not hold"
    UNDECIDED = "not decided (too few runs)"
    NO_DATA = "not measured"


def at_least(iv: Interval, t: float) -> Verdict:
    if iv.empty:
        return Verdict.NO_DATA
    if iv.lo >= t:
        return Verdict.HOLDS
    return Verdict.CAVEAT if iv.hi >= t else Verdict.FAILS


def at_most(iv: Interval, t: float) -> Verdict:
    if iv.empty:
        return Verdict.NO_DATA
    if iv.hi <= t:
        return Verdict.HOLDS
    return Verdict.CAVEAT if iv.lo <= t else Verdict.FAILS


def better(a: Interval, b: Interval) -> Verdict:
    if a.empty or b.empty:
        return Verdict.NO_DATA
    if a.lo > b.hi:
        return Verdict.HOLDS
    return Verdict.CAVEAT if a.estimate > b.estimate else Verdict.FAILS


def better_paired(a: GroupMetrics, b: GroupMetrics) -> tuple[Verdict, Interval]:
    """A does better than B on success: on the paired difference over the seeds both flew
    (the same scenes; ``metrics.success_difference``): holds if its interval lies above 0,
    caveat if only its estimate does, does not hold otherwise. Without two shared seeds,
    ``better`` on the two intervals, or not decided if either side has a single run."""
    d = success_difference(a, b)
    if d.empty or d.n < MIN_PAIRED:
        if a.runs < MIN_PAIRED or b.runs < MIN_PAIRED:
            return Verdict.UNDECIDED, d  # a single run's interval is a point
        return better(a.success, b.success), d
    if d.lo > 0.0:
        return Verdict.HOLDS, d
    return (Verdict.CAVEAT if d.estimate > 0.0 else Verdict.FAILS), d


def overlap(a: Interval, b: Interval) -> bool:
    return not (a.empty or b.empty) and a.lo <= b.hi and b.lo <= a.hi


def last_decisions(m: GroupMetrics) -> Interval:
    """The decisions of the last episode with data (the end of the learning curve)."""
    return next((iv for iv in reversed(m.curve) if not iv.empty), NO_DATA)


@dataclass(frozen=True, slots=True)
class ClaimRow:
    claim: str  # the paper's words
    where: str  # where the paper says it
    measured: str  # what was measured, on which runs
    figure: Interval
    percent: bool  # the figure is a fraction
    verdict: Verdict
    note: str  # the reading of the rule, and what else the figures say


Lookup = Mapping[GroupKey, GroupMetrics]


def main_group(metrics: Lookup, variant: str, learner: str) -> GroupMetrics | None:
    return metrics.get(GroupKey("main", variant, learner, "nominal", "default"))


def _trials_note(m: GroupMetrics, k: int) -> str:
    f, ld = m.found, m.learned

    def num(v: float) -> str:
        return "never" if math.isinf(v) else f"{v:g}"

    return (
        f"found within {k}: {f.within[k].fmt(percent=True)}; learned: median"
        f" {num(ld.median.estimate)}, max {num(ld.max)}; found: median {num(f.median.estimate)},"
        f" max {num(f.max)}; {ld.pairs} (run, state) pairs of {m.runs}"
        f" run{'' if m.runs == 1 else 's'},"
        f" {ld.undecided[k]} undecided"
    )


def _trials_claim(
    metrics: Lookup, variant: str, k: int, t: float, claim: str, where: str
) -> ClaimRow:
    m = main_group(metrics, variant, PFCBG)
    measured = f"PFC-BG, {variant}: (run, state) pairs learned within {k} trials"
    if m is None:
        return ClaimRow(claim, where, measured, NO_DATA, True, Verdict.NO_DATA, "no runs")
    iv = m.learned.within[k]
    verdict = at_least(iv, t)
    note = _trials_note(m, k)
    found_verdict = at_least(m.found.within[k], t)
    if verdict is Verdict.HOLDS and not math.isinf(m.learned.max) and m.learned.max > k:
        verdict = Verdict.CAVEAT
        note = f"some states took longer (max {m.learned.max:g}); " + note
    elif verdict is Verdict.FAILS and found_verdict is Verdict.HOLDS:
        note = f"the first correct choice does come within {k} trials; " + note
    return ClaimRow(claim, where, measured, iv, True, verdict, note)


def _fail_claim(metrics: Lookup, learner: str) -> ClaimRow:
    claim = f'{learner}: "could not choose the correct actions even with at least six trials"'
    where = "Comparative Evaluation, Fig. 12"
    measured = f"{learner}, window: (run, state) pairs learned within 6 trials"
    m = main_group(metrics, "window", learner)
    if m is None:
        return ClaimRow(claim, where, measured, NO_DATA, True, Verdict.NO_DATA, "no runs")
    iv = m.learned.within[6]
    note = f"success rate {m.success.fmt(percent=True)}; " + _trials_note(m, 6)
    return ClaimRow(claim, where, measured, iv, True, at_most(iv, FAIL), note)


def _better_claim(metrics: Lookup, variant: str, rival: str) -> ClaimRow:
    claim = f"PFC-BG does better than {rival} ({variant})"
    where = "Conclusion"
    measured = f"{variant}: success rate of PFC-BG minus {rival}'s, paired over the seeds both flew"
    a, b = main_group(metrics, variant, PFCBG), main_group(metrics, variant, rival)
    if a is None or b is None:
        return ClaimRow(claim, where, measured, NO_DATA, True, Verdict.NO_DATA, "no runs")
    verdict, d = better_paired(a, b)
    note = (
        f"PFC-BG {a.success.fmt(percent=True)}, {rival} {b.success.fmt(percent=True)};"
        f" decisions in the last episode {last_decisions(a).fmt(1)} (PFC-BG) against"
        f" {last_decisions(b).fmt(1)}"
    )
    if d.empty or d.n < MIN_PAIRED:
        measured = (
            f"{variant}: success rate of PFC-BG against {rival}'s (fewer than {MIN_PAIRED}"
            " shared seeds: the two intervals compared)"
        )
        return ClaimRow(claim, where, measured, a.success, True, verdict, note)
    return ClaimRow(claim, where, measured, d, True, verdict, note)


def claim_rows(metrics: Lookup) -> list[ClaimRow]:
    """Every claim of the paper the study measures, in the paper's order."""
    rows = [
        _trials_claim(
            metrics,
            "window",
            3,
            EVERY,
            '"In every state, the UAV can learn the correct policy within three trials"',
            "The UAV Flying Through Window Task",
        ),
        _trials_claim(
            metrics,
            "door",
            2,
            GENERALLY,
            '"Generally, the UAV can learn the correct action within two trials" (the spec\'s s8)',
            "The UAV Flying Through Door Task",
        ),
        _trials_claim(
            metrics,
            "door-split",
            2,
            GENERALLY,
            "the same, with s8 split by the cut side",
            "The UAV Flying Through Door Task",
        ),
    ]
    m = main_group(metrics, "obstacle", PFCBG)
    claim = '"UAV learns this correct action and continues moving right to avoid the obstacle"'
    measured = "PFC-BG, obstacle: success rate (past the pole, no crash)"
    if m is None:
        rows.append(
            ClaimRow(claim, "Obstacle Avoidance", measured, NO_DATA, True, Verdict.NO_DATA, "")
        )
    else:
        note = f"crash rate {m.crash_rate.fmt(percent=True)}; " + _trials_note(m, 3)
        verdict = at_least(m.success, OBSTACLE_SUCCESS)
        rows.append(ClaimRow(claim, "Obstacle Avoidance", measured, m.success, True, verdict, note))
    rows += [_fail_claim(metrics, learner) for learner in BASELINES]
    rows += [
        _better_claim(metrics, variant, rival)
        for variant in ("window", "door", "obstacle")
        for rival in BASELINES
    ]
    return [_few_runs(r) for r in rows]


def _few_runs(row: ClaimRow) -> ClaimRow:
    """A claim that holds on fewer than ``MIN_RUNS`` runs holds with caveat; any verdict on
    so few says so."""
    if row.verdict is Verdict.NO_DATA or row.figure.n >= MIN_RUNS:
        return row
    verdict = Verdict.CAVEAT if row.verdict is Verdict.HOLDS else row.verdict
    runs = "1 run" if row.figure.n == 1 else f"{row.figure.n} runs"
    note = f"only {runs}; " + row.note
    return ClaimRow(row.claim, row.where, row.measured, row.figure, row.percent, verdict, note)


# ---- the critic question -----------------------------------------------------------


class Match(Enum):
    BETTER = "does better than PFC-BG"
    MATCHES = "matches PFC-BG"
    WORSE = "does worse than PFC-BG"
    UNDECIDED = "not decided (too few shared seeds)"
    NO_DATA = "not measured"


def compare(pfcbg: GroupMetrics | None, other: GroupMetrics | None) -> Match:
    """``other`` against PFC-BG: on the success difference paired over the seeds both flew
    (at least ``MIN_PAIRED``), then on the decisions of the last episode."""
    if pfcbg is None or other is None or pfcbg.success.empty or other.success.empty:
        return Match.NO_DATA
    d = success_difference(other, pfcbg)
    if d.empty or d.n < MIN_PAIRED:
        return Match.UNDECIDED
    if d.lo > 0.0:
        return Match.BETTER
    if d.hi < 0.0:
        return Match.WORSE
    a, b = last_decisions(pfcbg), last_decisions(other)
    if a.empty or b.empty or overlap(a, b):
        return Match.MATCHES
    return Match.BETTER if b.hi < a.lo else Match.WORSE


@dataclass(frozen=True, slots=True)
class RivalRow:
    variant: str
    rival: str  # a learner name, or "pfcbg a=..." for PFC-BG at a tiny alpha
    pfcbg: GroupMetrics
    other: GroupMetrics
    match: Match


@dataclass(frozen=True, slots=True)
class CriticRow:
    """PFC-BG at one sensitivity setting against the same setting at the smallest alpha."""

    variant: str
    condition: str
    setting: str  # beta, gamma, scale of the pair
    alpha_small: float
    alpha: float
    small: GroupMetrics
    other: GroupMetrics
    difference: Interval  # other's success minus small's, paired over their shared seeds
    decided: bool  # at least MIN_PAIRED seeds shared: the difference has an interval
    matters: bool  # decided, and the difference's interval excludes 0
    helps: bool  # ... above 0: the larger alpha does better


def tiny_alpha_group(metrics: Lookup, variant: str) -> GroupMetrics | None:
    """PFC-BG at the smallest alpha of the sensitivity part (nominal conditions), of those
    the setting nearest PFC-BG's default: beta and gamma unset or the default's, reward
    scale 1."""
    cands = [
        m
        for k, m in metrics.items()
        if k.part == "sensitivity"
        and k.variant == variant
        and k.learner == PFCBG
        and k.condition == "nominal"
        and m.setting.alpha is not None
    ]
    if not cands:
        return None
    default = PfcbgConfig()

    def distance(m: GroupMetrics) -> tuple[float, int, int, int, str]:
        s = m.setting
        return (
            s.alpha or 0.0,
            int(s.beta not in (None, default.beta)),
            int(s.gamma not in (None, default.gamma)),
            int(s.reward_scale != 1.0),
            m.key.setting,
        )

    return min(cands, key=distance)


def rival_rows(metrics: Lookup) -> list[RivalRow]:
    """PFC-BG (main, nominal, default) against its closest rivals and against itself at a
    tiny alpha, for every variant measured."""
    rows: list[RivalRow] = []
    variants = sorted({k.variant for k in metrics if k.part == "main"})
    for variant in variants:
        p = main_group(metrics, variant, PFCBG)
        if p is None:
            continue
        for rival in (*RIVALS, *BASELINES):
            o = main_group(metrics, variant, rival)
            if o is not None:
                rows.append(RivalRow(variant, rival, p, o, compare(p, o)))
        tiny = tiny_alpha_group(metrics, variant)
        if tiny is not None:
            rows.append(RivalRow(variant, f"pfcbg {tiny.key.setting}", p, tiny, compare(p, tiny)))
    return rows


def _rest(m: GroupMetrics) -> str:
    """The setting without its alpha: ``b=0.1,g=default,s=1``."""
    s = m.setting

    def v(x: float | None) -> str:
        return "default" if x is None else f"{x:g}"

    return f"b={v(s.beta)},g={v(s.gamma)},s={s.reward_scale:g}"


def critic_rows(metrics: Lookup) -> list[CriticRow]:
    """Every PFC-BG sensitivity setting against the same beta, gamma and reward scale at
    the smallest alpha of the grid: where the critic's step changes the success rate."""
    by_rest: dict[tuple[str, str, str], list[GroupMetrics]] = {}
    for k, m in metrics.items():
        if k.part != "sensitivity" or k.learner != PFCBG or m.setting.alpha is None:
            continue
        by_rest.setdefault((k.variant, k.condition, _rest(m)), []).append(m)
    rows: list[CriticRow] = []
    for (variant, condition, rest), group in sorted(by_rest.items()):
        group.sort(key=lambda m: m.setting.alpha or 0.0)
        small = group[0]
        for other in group[1:]:
            d = success_difference(other, small)
            decided = not d.empty and d.n >= MIN_PAIRED
            matters = decided and (d.lo > 0.0 or d.hi < 0.0)
            rows.append(
                CriticRow(
                    variant,
                    condition,
                    rest,
                    small.setting.alpha or 0.0,
                    other.setting.alpha or 0.0,
                    small,
                    other,
                    d,
                    decided,
                    matters,
                    matters and d.lo > 0.0,
                )
            )
    return rows


SUCCEEDS = 0.9  # "where on the grid it succeeds": a success rate of at least this


@dataclass(frozen=True, slots=True)
class GridRow:
    """Where on the sensitivity grid one learner succeeds, on one variant and condition."""

    learner: str
    variant: str
    condition: str
    settings: int
    succeeds: tuple[str, ...]  # setting labels with a success estimate >= SUCCEEDS
    best: GroupMetrics
    worst: GroupMetrics


def grid_rows(metrics: Lookup) -> list[GridRow]:
    cells: dict[tuple[str, str, str], list[GroupMetrics]] = {}
    for k, m in metrics.items():
        if k.part == "sensitivity" and not m.success.empty:
            cells.setdefault((k.learner, k.variant, k.condition), []).append(m)
    rows = []
    for (learner, variant, condition), group in sorted(cells.items()):
        ranked = sorted(group, key=lambda m: (m.success.estimate, m.key.setting))
        rows.append(
            GridRow(
                learner,
                variant,
                condition,
                len(group),
                tuple(m.key.setting for m in group if m.success.estimate >= SUCCEEDS),
                ranked[-1],
                ranked[0],
            )
        )
    return rows


CRITIC_FREE = ("elimination", "q-learning-relative")  # no critic, the same relative reward


def critic_free_beaten(metrics: Lookup) -> list[tuple[GroupMetrics, GroupMetrics]] | None:
    """(PFC-BG at a sensitivity setting, a critic-free rival of the main part) where PFC-BG
    does better on the success difference paired over at least ``MIN_PAIRED`` shared
    seeds: a setting where the critic's machinery earns something the relative reward
    alone does not. None: nothing to compare (no PFC-BG map, no critic-free rival on its
    variants, or no pair with enough shared seeds)."""
    out = []
    comparable = 0
    for k, m in metrics.items():
        if k.part != "sensitivity" or k.learner != PFCBG or k.condition != "nominal":
            continue
        for rival in CRITIC_FREE:
            o = main_group(metrics, k.variant, rival)
            if o is None:
                continue
            verdict, d = better_paired(m, o)
            if d.empty or d.n < MIN_PAIRED:
                continue
            comparable += 1
            if verdict is Verdict.HOLDS:
                out.append((m, o))
    return out if comparable else None


def critic_answer(
    rows: Sequence[CriticRow],
    rivals: Sequence[RivalRow],
    beaten: Sequence[tuple[GroupMetrics, GroupMetrics]] | None = None,
) -> list[str]:
    """The critic question answered in plain words, one Markdown bullet a finding."""
    lines: list[str] = []

    def where(rs: Sequence[RivalRow]) -> str:
        return "; ".join(f"{r.rival} on {r.variant}" for r in rs)

    if rivals:
        matched = [r for r in rivals if r.match is Match.MATCHES]
        beat = [r for r in rivals if r.match is Match.BETTER]
        told = [r for r in rivals if r.match in (Match.BETTER, Match.MATCHES, Match.WORSE)]
        if matched:
            lines.append(
                "- Rivals that match PFC-BG (paired success difference holding 0, last-episode"
                f" decisions within each other's intervals): {where(matched)}."
            )
        elif told:
            lines.append("- No rival matches PFC-BG where the seeds tell.")
        if beat:
            lines.append(f"- Rivals that do better than PFC-BG: {where(beat)}.")
        few = [r for r in rivals if r.match is Match.UNDECIDED]
        if few:
            lines.append(
                f"- Too few seeds shared with PFC-BG to tell (fewer than {MIN_PAIRED}):"
                f" {where(few)}."
            )
    else:
        lines.append("- PFC-BG and its rivals were not both measured in the main part.")
    if beaten:
        more = "; ..." if len(beaten) > 6 else ""
        pairs = "; ".join(f"{m.key.setting} over {o.key.learner}" for m, o in beaten[:6])
        lines.append(
            "- Settings of the map where PFC-BG does better than a critic-free rival"
            f" (elimination or Q-learning on r(t+1) - r(t), main part): {pairs}{more}."
        )
    elif beaten is not None:
        lines.append(
            "- At no setting of the map does PFC-BG do better than elimination or Q-learning"
            " on r(t+1) - r(t) (paired success difference, where they share seeds)."
        )
    if not rows:
        lines.append(
            "- The sensitivity part holds no two PFC-BG settings that differ in alpha alone:"
            " whether the critic matters was not measured."
        )
        return lines
    decided = [r for r in rows if r.decided]
    matters = [r for r in decided if r.matters]
    helps = [r for r in matters if r.helps]
    if not decided:
        lines.append(
            f"- Whether the critic matters is not decided: none of the {len(rows)} pairs of"
            f" PFC-BG settings that differ in alpha alone share {MIN_PAIRED} seeds (the map"
            " has too few seeds a point); their success rates are in the table below."
        )
        return lines
    apart = len(rows) - len(decided)
    also = f" ({apart} more pairs have too few shared seeds to tell)" if apart else ""
    if not matters:
        lines.append(
            f"- No setting makes the critic matter: in all {len(decided)} comparisons of"
            " PFC-BG at a larger alpha (a critic that moves) with the same beta, gamma and"
            " reward scale at the smallest alpha, the paired success difference's interval"
            f" holds 0{also}."
        )
    elif not helps:
        lines.append(
            "- No setting makes the critic help: a larger alpha changes the success rate"
            f" beyond its interval in {len(matters)} of {len(decided)} comparisons, every"
            f" time for the worse{also}."
        )
    else:
        listed = "; ".join(f"{r.variant} {r.setting} a={r.alpha:g}" for r in helps[:6])
        lines.append(
            "- The critic helps somewhere: a larger alpha changes the success rate beyond its"
            f" interval in {len(matters)} of {len(decided)} comparisons, for the better in"
            f" {len(helps)} ({listed}{'; ...' if len(helps) > 6 else ''}), for the worse in"
            f" {len(matters) - len(helps)}{also}."
        )
    return lines
