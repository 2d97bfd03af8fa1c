"""The study's report: ``write_report(store, out_dir)`` writes ``out_dir/README.md`` and its
PNGs from the results store alone (its runs and its meta), nothing else.

Sections: how it was made (command, date, code version, the store's meta), what the plan
covered (runs per part, and what each part varies), the paper's claims beside the measured
figures with verdicts (``claims``), the main results per variant, the trials per state,
the critic question (rivals, the alpha pairs of the sensitivity map, the heatmaps),
robustness, example trajectories, and the definitions (``metrics``, ``bootstrap``).
"""

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Protocol

from evaluation.study import figures
from evaluation.study.bootstrap import B_DEFAULT, LEVEL, Interval
from evaluation.study.claims import (
    BASELINES,
    PFCBG,
    RULES,
    SUCCEEDS,
    ClaimRow,
    CriticRow,
    GridRow,
    RivalRow,
    Verdict,
    better_paired,
    claim_rows,
    critic_answer,
    critic_free_beaten,
    critic_rows,
    grid_rows,
    last_decisions,
    rival_rows,
)
from evaluation.study.errors import StudyError
from evaluation.study.metrics import (
    CURVE_EPISODES,
    THRESHOLD_95,
    WINDOW_95,
    WITHIN,
    GroupKey,
    GroupMetrics,
    StateRow,
    compute_group,
    group_records,
    per_state,
)
from evaluation.study.records import PARTS, RunRecord
from evaluation.trials import PAPER_TRIALS
from mission.errors import MissionError
from mission.flight_log import scene_record
from mission.scenes import default_scene
from pfcbg.states import Task
from sim_camera.errors import SimCameraError

REPORT_NAME = "README.md"
TRAJECTORY_LEARNERS = ("pfcbg", "q-learning", "actor-critic")


class ReportSource(Protocol):
    """What the report reads of a ``ResultStore``."""

    def records(self, part: str | None = None) -> Iterable[RunRecord]: ...

    def meta(self) -> dict[str, str]: ...


@dataclass(frozen=True, slots=True)
class Report:
    """What ``build_report`` measured, before it is written (the tests read it)."""

    records: tuple[RunRecord, ...]
    metrics: Mapping[GroupKey, GroupMetrics]
    claims: tuple[ClaimRow, ...]
    rivals: tuple[RivalRow, ...]
    critic: tuple[CriticRow, ...]
    grid: tuple[GridRow, ...]
    beaten: tuple[tuple[GroupMetrics, GroupMetrics], ...] | None
    states: Mapping[str, tuple[int, tuple[StateRow, ...]]]  # variant -> (k, PFC-BG's states)


def claimed_trials(variant: str) -> int:
    """The paper's trials of a variant: two on the door, three elsewhere."""
    return 2 if variant.startswith("door") else PAPER_TRIALS


def build_report(store: ReportSource, b: int = B_DEFAULT) -> Report:
    """Every measure of the store's runs (``metrics``) and the claims decided on them."""
    records = tuple(store.records())
    groups = group_records(records)
    metrics = {key: compute_group(key, groups[key], b) for key in sorted(groups)}
    beaten = critic_free_beaten(metrics)
    states = {}
    for key in metrics:
        if (key.part, key.learner, key.condition, key.setting) == (
            "main",
            PFCBG,
            "nominal",
            "default",
        ):
            k = claimed_trials(key.variant)
            states[key.variant] = (k, tuple(per_state(groups[key], k, key.label(), b)))
    return Report(
        records,
        metrics,
        tuple(claim_rows(metrics)),
        tuple(rival_rows(metrics)),
        tuple(critic_rows(metrics)),
        tuple(grid_rows(metrics)),
        None if beaten is None else tuple(beaten),
        states,
    )


# ---- formatting ----------------------------------------------------------------------


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(_cell(h) for h in header) + " |"]
    lines.append("|" + "|".join("---" for _ in header) + "|")
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return [*lines, ""]


def pct(iv: Interval) -> str:
    return iv.fmt(percent=True)


def num(v: float) -> str:
    if math.isnan(v):
        return "-"
    return "never" if math.isinf(v) else f"{v:g}"


def _reasons(m: GroupMetrics) -> str:
    """``hit the wall: 4, 2 % [0, 5]; ...``: each reason's count and rate."""
    return (
        "; ".join(
            f"{reason}: {n}, {pct(m.crash_reason_rates[reason])}"
            for reason, n in m.crash_reasons.items()
        )
        or "-"
    )


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


# ---- sections ------------------------------------------------------------------------


def _header(store: ReportSource, command: str, now: datetime) -> list[str]:
    meta = store.meta()
    lines = [
        "# The reproduction study (issue 11): report",
        "",
        f"- Command: `{command}`",
        f"- Written: {now.strftime('%Y-%m-%d %H:%M UTC')}",
        f"- Code version (of the runs): `{meta.get('code_version', 'unknown')}`",
        "- Made from the results store alone. Intervals: percentile bootstrap"
        f" {100 * LEVEL:.0f} % over seeds (the run is the unit resampled), B = {B_DEFAULT},"
        " seeded: the same store gives the same report.",
        "",
    ]
    if meta:
        lines += ["The store's meta:", ""]
        lines += table(("key", "value"), ((k, f"`{v}`") for k, v in sorted(meta.items())))
    return lines


def _coverage(report: Report, meta: Mapping[str, str]) -> list[str]:
    lines = ["## What the plan covered", ""]
    if "plan" in meta:
        covers = f": {meta['covers']}" if meta.get("covers") else ""
        lines += [f"The {meta['plan']} plan{covers}.", ""]
    rows = []
    for part in (*PARTS, *sorted({r.spec.part for r in report.records} - set(PARTS))):
        runs = [r for r in report.records if r.spec.part == part]
        if not runs:
            rows.append((part, "0", "-", "-", "-", "-", "-", "-"))
            continue

        def names(values: Iterable[str]) -> str:
            return ", ".join(sorted(set(values)))

        seeds = sorted({r.spec.seed for r in runs})
        rows.append(
            (
                part,
                str(len(runs)),
                names(r.spec.variant for r in runs),
                names(r.spec.learner for r in runs),
                f"{len(seeds)} ({seeds[0]}..{seeds[-1]})",
                names(str(r.spec.episodes) for r in runs),
                names(r.spec.condition.name for r in runs),
                str(len({r.spec.setting.label() for r in runs})),
            )
        )
    lines += table(
        (
            "part",
            "runs",
            "variants",
            "learners",
            "seeds",
            "episodes per run",
            "conditions",
            "settings",
        ),
        rows,
    )
    episodes = sum(len(r.episodes) for r in report.records)
    decisions = sum(len(r.decisions) for r in report.records)
    wall = sum(r.wall_s for r in report.records)
    lines += [
        f"In all: {len(report.records)} runs, {episodes} episodes, {decisions} decisions,"
        f" {wall / 60.0:.1f} min of run time summed over the runs"
        f" ({wall / max(1, episodes):.2f} s an episode).",
        "",
    ]
    return lines


def _claims(report: Report) -> list[str]:
    lines = ["## The paper's claims", ""]
    rows = [
        (
            c.claim,
            c.where,
            c.measured,
            c.figure.fmt(percent=c.percent),
            f"**{c.verdict.value}**",
            c.note,
        )
        for c in report.claims
    ]
    lines += table(("claim", "paper", "measured", "figure [95 %]", "verdict", "also"), rows)
    counts = {v: sum(1 for c in report.claims if c.verdict is v) for v in Verdict}
    lines += [
        "In short: " + ", ".join(f"{n} {v.value}" for v, n in counts.items() if n) + ".",
        "",
        "The rules (evaluation/study/claims.py), the same whatever the store holds:",
        "",
    ]
    lines += [f"- {rule}" for rule in RULES] + [""]
    return lines


def _main_groups(report: Report, variant: str) -> list[GroupMetrics]:
    gs = [
        m
        for k, m in report.metrics.items()
        if k.part == "main" and k.variant == variant and k.condition == "nominal"
    ]
    return sorted(gs, key=lambda m: (m.key.learner != PFCBG, m.key.setting != "default", m.key))


def _learner_label(m: GroupMetrics) -> str:
    return m.key.learner if m.key.setting == "default" else f"{m.key.learner} ({m.key.setting})"


def _main(report: Report, out_dir: Path, pngs: list[str]) -> list[str]:
    lines = ["## Main results (nominal conditions)", ""]
    variants = sorted({k.variant for k in report.metrics if k.part == "main"})
    if not variants:
        return [*lines, "The store holds no run of the main part.", ""]
    for variant in variants:
        lines += [f"### {variant}", ""]
        header = [
            "learner",
            "runs",
            "success",
            *(f"decisions, ep. {k}" for k in CURVE_EPISODES),
            "goal starts",
            "episodes to 95 %",
            "crashes",
            "crash reasons",
        ]
        rows = []
        for m in _main_groups(report, variant):
            rows.append(
                (
                    _learner_label(m),
                    str(m.runs),
                    pct(m.success),
                    *(
                        m.decisions_at[k].fmt(1)
                        + (f" ({m.goal_starts_at[k]} apart)" if m.goal_starts_at[k] else "")
                        for k in CURVE_EPISODES
                    ),
                    f"{m.goal_starts} of {m.episodes}",
                    m.episodes_to_95.fmt(0),
                    pct(m.crash_rate),
                    _reasons(m),
                )
            )
        lines += table(header, rows)
    groups = [
        m
        for k, m in report.metrics.items()
        if k.part == "main" and k.condition == "nominal" and k.setting == "default"
    ]
    paper = [m for m in groups if m.key.learner in (PFCBG, *BASELINES)]
    rivals = [m for m in groups if m.key.learner not in BASELINES]
    figures_of = [("learning-curves.png", paper, "PFC-BG and the paper's baselines")]
    if any(m.key.learner != PFCBG for m in rivals):
        figures_of.append(("learning-curves-rivals.png", rivals, "PFC-BG and the other learners"))
    for name, chosen, what in figures_of:
        if not chosen:
            continue
        figures.learning_curves_png(
            out_dir / name, chosen, f"Learning curves: {what} (main part, nominal)"
        )
        pngs.append(name)
        lines += [f"![learning curves: {what}]({name})", ""]
    lines += [
        "Decisions per episode and success rate per episode: the mean over seeds, the band"
        " its 95 % interval; an episode that started in the goal is left out of both.",
        "",
    ]
    return lines


def _trials(report: Report, out_dir: Path, pngs: list[str]) -> list[str]:
    lines = ["## Trials until the correct action, per state", ""]
    variants = sorted({k.variant for k in report.metrics if k.part == "main"})
    if not variants:
        return [*lines, "No run of the main part.", ""]
    header = [
        "learner",
        "(run, state) pairs",
        "found: median",
        "found: max",
        *(f"found within {k}" for k in (3, 2)),
        "learned: median",
        "learned: max",
        *(f"learned within {k}" for k in WITHIN),
        "undecided (3)",
    ]
    for variant in variants:
        lines += [f"### {variant}", ""]
        rows = []
        for m in _main_groups(report, variant):
            f, ld = m.found, m.learned
            rows.append(
                (
                    _learner_label(m),
                    str(ld.pairs),
                    f.median.fmt(0),
                    num(f.max),
                    *(pct(f.within[k]) for k in (3, 2)),
                    ld.median.fmt(0),
                    num(ld.max),
                    *(pct(ld.within[k]) for k in WITHIN),
                    f"{f.undecided[3]} / {ld.undecided[3]}",
                )
            )
        lines += table(header, rows)
        if variant in report.states:
            k, states = report.states[variant]
            lines += [f"PFC-BG state by state (within {k} trials, the paper's figure here):", ""]
            lines += table(
                (
                    "state",
                    "correct",
                    "runs in it",
                    "trials a run (median)",
                    "found at (median)",
                    f"found within {k}",
                    f"learned within {k}",
                    "not learned by the end",
                ),
                (
                    (
                        st.state,
                        ", ".join(st.correct),
                        str(st.runs),
                        f"{st.trials:g}",
                        st.found.fmt(0),
                        pct(st.found_within),
                        pct(st.learned_within),
                        f"{st.not_learned} of {st.runs}",
                    )
                    for st in states
                ),
            )
    groups = [
        m
        for k, m in report.metrics.items()
        if k.part == "main" and k.condition == "nominal" and k.setting == "default"
    ]
    name = "trials-per-state.png"
    figures.trials_hist_png(out_dir / name, groups, "Trials per state (main part, nominal)")
    pngs.append(name)
    lines += [
        f"![trials per state]({name})",
        "",
        "A trial is one decision made in the state, counted over the whole run. *Found*: the"
        " trial of the first correct choice; *learned*: the trials after which the greedy"
        " choice was correct at every later trial of the run. *Undecided* (found / learned):"
        " pairs visited too few times to tell within three trials, left out of the fractions.",
        "",
    ]
    return lines


def _matters(c: CriticRow) -> str:
    if not c.decided:
        return "not decided"
    if c.matters:
        return "yes, helps" if c.helps else "yes, hurts"
    return "no"


def _critic(report: Report, out_dir: Path, pngs: list[str]) -> list[str]:
    lines = ["## The critic question", ""]
    lines += [*critic_answer(report.critic, report.rivals, report.beaten), ""]
    if report.rivals:
        lines += [
            "PFC-BG (main part, nominal, default settings) against its closest rivals, the"
            " paper's baselines and itself at the sensitivity map's smallest alpha:",
            "",
        ]
        rival_table = [
            (
                r.variant,
                r.rival,
                f"{r.other.runs} / {r.pfcbg.runs}",
                pct(r.other.success),
                pct(r.pfcbg.success),
                last_decisions(r.other).fmt(1),
                last_decisions(r.pfcbg).fmt(1),
                pct(r.other.learned.within[3]),
                pct(r.pfcbg.learned.within[3]),
                f"**{r.match.value}**",
            )
            for r in report.rivals
        ]
        lines += table(
            (
                "variant",
                "rival",
                "runs (rival / PFC-BG)",
                "success",
                "PFC-BG success",
                "decisions, last ep.",
                "PFC-BG's",
                "learned within 3",
                "PFC-BG's",
                "verdict",
            ),
            rival_table,
        )
    if report.critic:
        lines += [
            "PFC-BG's alpha (the critic's step, Eq. 9) against the smallest alpha of the map,"
            " the rest of the setting the same; 'matters': the success difference, paired over"
            " the seeds both flew, has an interval without 0:",
            "",
        ]
        critic_table = [
            (
                c.variant,
                c.condition,
                c.setting,
                f"{c.alpha_small:g}",
                pct(c.small.success),
                f"{c.alpha:g}",
                pct(c.other.success),
                pct(c.difference)
                if c.decided
                else f"{c.difference.fmt(percent=True)} (too few seeds)",
                _matters(c),
            )
            for c in report.critic
        ]
        lines += table(
            (
                "variant",
                "condition",
                "beta, gamma, scale",
                "small alpha",
                "success",
                "alpha",
                "success",
                "difference",
                "critic matters",
            ),
            critic_table,
        )
    sens = [m for k, m in report.metrics.items() if k.part == "sensitivity"]
    if not sens:
        return [*lines, "The store holds no run of the sensitivity part.", ""]
    lines += ["### The sensitivity map", ""]
    lines += [
        f"Where on the grid each learner succeeds (success rate >= {100 * SUCCEEDS:.0f} %):",
        "",
    ]
    lines += table(
        ("learner", "variant", "condition", "settings", "succeeds at", "best", "worst"),
        (
            (
                g.learner,
                g.variant,
                g.condition,
                str(g.settings),
                f"{len(g.succeeds)} of {g.settings}"
                + (f": {', '.join(g.succeeds[:8])}" if g.succeeds else "")
                + (", ..." if len(g.succeeds) > 8 else ""),
                f"{g.best.key.setting}: {pct(g.best.success)}",
                f"{g.worst.key.setting}: {pct(g.worst.success)}",
            )
            for g in report.grid
        ),
    )
    sens_table = [
        (
            m.key.variant,
            m.key.learner,
            m.key.condition,
            m.key.setting,
            str(m.runs),
            pct(m.success),
            last_decisions(m).fmt(1),
            pct(m.learned.within[3]),
        )
        for m in sorted(sens, key=lambda m: m.key)
    ]
    lines += table(
        (
            "variant",
            "learner",
            "condition",
            "setting",
            "runs",
            "success",
            "decisions, last ep.",
            "learned within 3",
        ),
        sens_table,
    )
    cells = sorted({(m.key.learner, m.key.variant, m.key.condition) for m in sens})
    for learner, variant, condition in cells:
        groups = [
            m
            for m in sens
            if (m.key.learner, m.key.variant, m.key.condition) == (learner, variant, condition)
        ]
        name = f"sensitivity-{_slug(learner)}-{_slug(variant)}-{_slug(condition)}.png"
        figures.sensitivity_png(
            out_dir / name,
            groups,
            f"Sensitivity: {learner} on {variant} ({condition})",
        )
        pngs.append(name)
        lines += [f"![sensitivity of {learner} on {variant}]({name})", ""]
    return lines


def _robustness(report: Report, out_dir: Path, pngs: list[str]) -> list[str]:
    lines = ["## Robustness: camera noise and wind", ""]
    rob = [m for k, m in report.metrics.items() if k.part == "robustness"]
    if not rob:
        return [*lines, "The store holds no run of the robustness part.", ""]
    learners = {m.key.learner for m in rob}
    variants = {m.key.variant for m in rob}
    conditions = {m.key.condition for m in rob}
    # the main part's nominal runs of the same learners are the reference when the
    # robustness part does not fly nominal itself
    reference = [
        m
        for k, m in report.metrics.items()
        if k.part == "main"
        and k.condition == "nominal"
        and k.setting == "default"
        and k.learner in learners
        and k.variant in variants
        and "nominal" not in conditions
    ]
    groups = sorted(
        [*reference, *rob],
        key=lambda m: (m.key.variant, m.key.condition != "nominal", m.key.condition, m.key),
    )
    rows = [
        (
            m.key.variant,
            m.key.condition + (" (main part)" if m.key.part == "main" else ""),
            _learner_label(m),
            str(m.runs),
            pct(m.success),
            last_decisions(m).fmt(1),
            pct(m.crash_rate),
            _reasons(m),
        )
        for m in groups
    ]
    lines += table(
        (
            "variant",
            "condition",
            "learner",
            "runs",
            "success",
            "decisions, last ep.",
            "crashes",
            "crash reasons",
        ),
        rows,
    )
    edge = []
    by = {(m.key.variant, m.key.condition, m.key.learner): m for m in groups}
    cells = {(m.key.variant, m.key.condition) for m in groups}
    for variant, condition in sorted(cells, key=lambda c: (c[0], c[1] != "nominal", c[1])):
        p = by.get((variant, condition, PFCBG))
        if p is None:
            continue
        for rival in BASELINES:
            o = by.get((variant, condition, rival))
            if o is not None:
                verdict, d = better_paired(p, o)
                edge.append(
                    (
                        variant,
                        condition,
                        rival,
                        pct(p.success),
                        pct(o.success),
                        pct(d),
                        f"**{verdict.value}**",
                    )
                )
    if edge:
        lines += ["Does PFC-BG's edge survive? (PFC-BG does better than the rival, success)", ""]
        header = ("variant", "condition", "rival", "PFC-BG", "rival", "difference, paired")
        lines += table((*header, "PFC-BG better"), edge)
    name = "robustness.png"
    figures.robustness_png(out_dir / name, groups, "Robustness: success rate per condition")
    pngs.append(name)
    lines += [f"![robustness]({name})", ""]
    return lines


def _scene(variant: str, scene_seed: int) -> dict[str, Any]:
    """The scene record of a variant's default scene (no solids if it cannot be made)."""
    try:
        task = Task(variant.split("-")[0])
        return scene_record(default_scene(task, seed=scene_seed))
    except (ValueError, MissionError, SimCameraError):
        return {"objects": []}


def _trajectories(report: Report, out_dir: Path, pngs: list[str]) -> list[str]:
    lines = ["## Example trajectories", ""]
    main = [
        r
        for r in report.records
        if r.spec.part == "main"
        and r.spec.condition.name == "nominal"
        and r.spec.setting.is_default
    ]
    if not main:
        return [*lines, "No run of the main part.", ""]
    for variant in sorted({r.spec.variant for r in main}):
        runs = [r for r in main if r.spec.variant == variant]
        seed = min(r.spec.seed for r in runs)
        by_learner = {r.spec.learner: r for r in runs if r.spec.seed == seed}
        chosen = [n for n in TRAJECTORY_LEARNERS if n in by_learner] or sorted(by_learner)[:3]
        first = by_learner[chosen[0]]
        flown = sorted({d.episode for d in first.decisions})  # episodes with a decision
        for episode in sorted({flown[0], flown[-1]} if flown else set()):
            ep = next((e for e in first.episodes if e.episode == episode), None)
            if ep is None:
                continue
            name = f"trajectory-{_slug(variant)}-seed{seed}-ep{episode}.png"
            made = figures.trajectories_png(
                out_dir / name,
                _scene(variant, ep.scene_seed),
                [(n, by_learner[n]) for n in chosen],
                episode,
                f"{variant}, seed {seed}, episode {episode} (scene seed {ep.scene_seed}):"
                " the same scene for every learner",
            )
            if made is not None:
                pngs.append(name)
                lines += [f"![{variant} episode {episode}]({name})", ""]
    lines += [
        "Tracks: the pose at each decision's frame (the store keeps no other), joined by"
        " straight lines; the first decision's pose stands for the start.",
        "",
    ]
    return lines


def _definitions() -> list[str]:
    return [
        "## Definitions",
        "",
        "- Success rate: successes over the episodes that asked for a decision, pooled over"
        " the runs; an episode that started in the goal (no decision asked) is left out of"
        " every measure and counted apart ('goal starts').",
        f"- Decisions at episode k: the mean over runs of the decisions in episode k"
        f" (k = {', '.join(str(k) for k in CURVE_EPISODES)}), runs whose episode k started in"
        " the goal left out ('apart').",
        f"- Episodes to {100 * THRESHOLD_95:.0f} %: the first episode from which the success"
        f" rate over runs, pooled over {WINDOW_95} episodes at a time, stays at or above"
        f" {100 * THRESHOLD_95:.0f} % in every later window of {WINDOW_95} that fits in the run"
        f" (the last window starts {WINDOW_95 - 1} episodes before the end); 'never' if it"
        " does not.",
        "- Trials per state: evaluation/trials.py over all the decisions of a run in the"
        " order flown; medians and maxima pooled over the (run, state) pairs, 'never' for a"
        " state never found / not learned.",
        "- Crashes: crash episodes over the counted episodes, and their reasons as the"
        " simulator gave them.",
        "",
    ]


def write_report(
    store: ReportSource,
    out_dir: Path,
    *,
    command: str | None = None,
    now: datetime | None = None,
    b: int = B_DEFAULT,
) -> Path:
    """Write ``out_dir/README.md`` and its PNGs from ``store``; returns the Markdown's path.

    ``command`` is the command line the report says made it (default: this call)."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StudyError(f"report: cannot make {out_dir}: {exc}") from exc
    report = build_report(store, b)
    pngs: list[str] = []
    when = now or datetime.now(UTC)
    path = out_dir / REPORT_NAME
    try:
        text = [
            *_header(store, command or f"write_report(store, {str(out_dir)!r})", when),
            *_coverage(report, store.meta()),
            *_claims(report),
            *_main(report, out_dir, pngs),
            *_trials(report, out_dir, pngs),
            *_critic(report, out_dir, pngs),
            *_robustness(report, out_dir, pngs),
            *_trajectories(report, out_dir, pngs),
            *_definitions(),
        ]
        path.write_text("\n".join(text), encoding="utf-8")
    except OSError as exc:
        raise StudyError(f"report: cannot write into {out_dir}: {exc}") from exc
    return path
