"""The study's report (evaluation/study/report.py) made from a real SQLite results store
filled through its API: synthetic runs whose learning is set by hand, plus one real
in-process run; and the claims' verdict rules on runs built to hold and to fail them."""

import random
import re
from collections.abc import Iterator, Mapping
from pathlib import Path

import matplotlib.image
import pytest

from evaluation.study.bootstrap import B_DEFAULT, Interval
from evaluation.study.claims import (
    Match,
    Verdict,
    at_least,
    at_most,
    better,
    claim_rows,
    compare,
    critic_answer,
    critic_rows,
)
from evaluation.study.metrics import GroupKey, GroupMetrics, compute_all, compute_group, group_key
from evaluation.study.records import (
    NOMINAL,
    Condition,
    DecisionRow,
    EpisodeRow,
    RunRecord,
    RunSpec,
    Setting,
    scene_seed,
)
from evaluation.study.report import REPORT_NAME, build_report, pct, write_report
from evaluation.study.store import ResultStore
from evaluation.study.worker import run_spec

VERSION = "test"
ALL = ("left", "right", "up", "down")
STATES = {  # a few states of each variant with their correct action
    "window": (("S2", "left"), ("S4", "up"), ("S6", "right"), ("S8", "down")),
    "obstacle": (("LEFT", "right"), ("RIGHT", "left")),
}
NOISE = Condition("noise-1", noise_sigma=8.0, blur_sigma_px=0.5)
DEFAULT_SETTING = Setting()
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def synthetic_run(
    variant: str,
    learner: str,
    seed: int,
    episodes: int,
    learns_after: int | None,
    part: str = "main",
    condition: Condition = NOMINAL,
    setting: Setting = DEFAULT_SETTING,
) -> RunRecord:
    """A run whose learner picks a wrong action and keeps a wrong greedy set for the first
    ``learns_after`` trials of a state, then the correct one for good (None: never: it
    picks at random and its greedy set stays all four). An episode visits two states and
    succeeds if it ended each with a correct choice; one in ten starts in the goal."""
    rng = random.Random(f"{variant}/{learner}/{seed}/{part}/{condition.name}/{setting}")
    spec = RunSpec(variant, learner, seed, episodes, condition, setting, part)
    visits: dict[str, int] = {}
    rows: list[EpisodeRow] = []
    decisions: list[DecisionRow] = []
    for k in range(1, episodes + 1):
        if rng.random() < 0.1:
            rows.append(EpisodeRow(k, scene_seed(seed, k), "success", 0, 2.0, "", True))
            continue
        n, ok = 0, True
        for state, correct in rng.sample(STATES[variant], 2):
            for _ in range(3):
                greedy: tuple[str, ...]
                v = visits.get(state, 0)
                visits[state] = v + 1
                if learns_after is not None and v >= learns_after:
                    action, greedy = correct, (correct,)
                elif learns_after is not None:
                    action, greedy = next(a for a in ALL if a != correct), ALL
                else:
                    action, greedy = rng.choice(ALL), ALL
                pos = (0.1 * n, 0.05 * n * (1 if k % 2 else -1), -2.0 + 0.02 * n)
                decisions.append(DecisionRow(k, n, state, action, greedy, (correct,), *pos))
                n += 1
                if action == correct:
                    break
            else:
                ok = False
        outcome, reason = (
            ("success", "") if ok else rng.choice([("crash", "hit the wall"), ("timeout", "")])
        )
        rows.append(EpisodeRow(k, scene_seed(seed, k), outcome, n, 10.0, reason, False))
    return RunRecord(spec, tuple(rows), tuple(decisions), 0.5, VERSION)


def synthetic_runs() -> list[RunRecord]:
    runs = []
    for variant in ("window",):  # obstacle runs: the verdict tests below
        for learner, learns in (
            ("pfcbg", 1),
            ("elimination", 1),
            ("q-learning", None),
            ("actor-critic", None),
        ):
            runs += [synthetic_run(variant, learner, s, 6, learns) for s in range(5)]
    for alpha, learns in ((0.0001, 1), (0.1, None)):
        setting = Setting(alpha=alpha, beta=0.1, gamma=1.0)
        runs += [
            synthetic_run("window", "pfcbg", s, 4, learns, "sensitivity", setting=setting)
            for s in range(3)
        ]
    for learner, learns in (("pfcbg", 1), ("q-learning", None)):
        runs += [
            synthetic_run("window", learner, s, 4, learns, "robustness", NOISE) for s in range(3)
        ]
    return runs


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Path, str, ResultStore]]:
    root = tmp_path_factory.mktemp("study")
    store = ResultStore.open(root / "results.sqlite", VERSION)
    for record in synthetic_runs():
        store.add(record)
    # one real run: PFC-BG flying an in-process door episode
    store.add(
        run_spec(RunSpec("door", "pfcbg", 0, 1, NOMINAL, Setting(), "main"), code_version=VERSION)
    )
    path = write_report(store, root / "report", command="pfcbg-study report (test)")
    yield path, path.read_text(encoding="utf-8"), store
    store.close()


SECTIONS = (
    "# The reproduction study (issue 11): report",
    "## What the plan covered",
    "## The paper's claims",
    "## Main results (nominal conditions)",
    "## Trials until the correct action, per state",
    "## The critic question",
    "### The sensitivity map",
    "## Robustness: camera noise and wind",
    "## Example trajectories",
    "## Definitions",
)


def test_the_report_has_every_section_and_says_how_it_was_made(
    written: tuple[Path, str, ResultStore],
) -> None:
    path, text, store = written
    assert path.name == REPORT_NAME
    lines = text.splitlines()
    for heading in SECTIONS:
        assert heading in lines, heading
    assert "`pfcbg-study report (test)`" in text
    assert f"Code version (of the runs): `{store.meta()['code_version']}`" in text
    assert re.search(r"Written: \d{4}-\d\d-\d\d \d\d:\d\d UTC", text)
    # the plan's coverage: runs per part, as the store holds them
    counts = {p: sum(1 for _ in store.records(p)) for p in ("main", "sensitivity", "robustness")}
    assert counts == {"main": 21, "sensitivity": 6, "robustness": 6}
    for part, n in counts.items():
        assert re.search(rf"^\| {part} \| {n} \|", text, re.M), part


def test_every_png_it_names_exists_and_is_a_png(written: tuple[Path, str, ResultStore]) -> None:
    path, text, _ = written
    names = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert {"learning-curves.png", "trials-per-state.png", "robustness.png"} <= set(names)
    assert any(n.startswith("sensitivity-pfcbg-window") for n in names)
    assert any(n.startswith("trajectory-door-seed0") for n in names)  # the real run's
    for name in names:
        png = path.parent / name
        assert png.read_bytes()[:8] == PNG_MAGIC, name
        image = matplotlib.image.imread(png)
        assert image.shape[0] > 100 and image.shape[1] > 100
    assert sorted(p.name for p in path.parent.glob("*.png")) == sorted(names)


def _section(text: str, heading: str) -> str:
    start = text.index(heading + "\n")
    end = text.find("\n### ", start + len(heading))
    end2 = text.find("\n## ", start + len(heading))
    ends = [e for e in (end, end2) if e != -1]
    return text[start : min(ends) if ends else len(text)]


def test_the_tables_carry_what_metrics_computes_from_the_store(
    written: tuple[Path, str, ResultStore],
) -> None:
    _, text, store = written
    metrics = compute_all(store)
    main = text[text.index("## Main results") : text.index("## Trials until")]
    trials = text[text.index("## Trials until") : text.index("## The critic question")]
    checked = 0
    for key, m in metrics.items():
        if key.part != "main":
            continue
        row = f"| {key.learner} | {m.runs} | {pct(m.success)} | {m.decisions_at[1].fmt(1)}"
        assert row in _section(main, f"### {key.variant}"), row
        trials_row = f"| {key.learner} | {m.learned.pairs} | {m.found.median.fmt(0)} |"
        assert trials_row in _section(trials, f"### {key.variant}"), trials_row
        checked += 1
    # PFC-BG state by state: each state's learned-within-k figure as per_state has it
    k, states = build_report(store, b=B_DEFAULT).states["window"]
    assert k == 3
    window_trials = _section(trials, "### window")
    assert "PFC-BG state by state (within 3 trials" in window_trials
    for st in states:
        assert f"| {st.state} | {', '.join(st.correct)} | {st.runs} |" in window_trials
        assert pct(st.learned_within) in window_trials
    assert checked == 5  # the synthetic window's 4 learners, and the real door run
    # the real run: its outcomes are the store's
    real = metrics[next(k for k in metrics if k.variant == "door")]
    record = next(r for r in store.records("main") if r.spec.variant == "door")
    wins = sum(e.outcome == "success" for e in record.episodes if not e.started_in_goal)
    counted = sum(not e.started_in_goal for e in record.episodes)
    assert real.success.estimate == pytest.approx(wins / max(1, counted))
    # the claims: the window's three trials, as metrics has it
    window = metrics[
        next(
            k
            for k in metrics
            if k.variant == "window" and k.learner == "pfcbg" and k.part == "main"
        )
    ]
    claims = text[text.index("## The paper's claims") : text.index("## Main results")]
    claim_line = next(line for line in claims.splitlines() if "within three trials" in line)
    assert window.learned.within[3].fmt(percent=True) in claim_line
    assert "**holds**" in claim_line  # learns after one trial in every state


def test_the_critic_section_says_where_a_rival_matches(
    written: tuple[Path, str, ResultStore],
) -> None:
    _, text, _ = written
    critic = text[text.index("## The critic question") : text.index("## Robustness")]
    # elimination learns as PFC-BG does in these runs; q-learning never does
    answer = critic.split("\n\n")[1]
    assert re.search(r"^- Rivals that match PFC-BG .*elimination on window", answer, re.M)
    assert re.search(
        r"^- No setting makes the critic help: .* every time for the worse", answer, re.M
    )
    assert re.search(r"\| window \| elimination \|.*\*\*matches PFC-BG\*\* \|", critic)
    assert re.search(r"\| window \| q-learning \|.*\*\*does worse than PFC-BG\*\* \|", critic)
    # alpha 0.1 never learns where 0.0001 does: the critic matters there, and hurts
    assert re.search(
        r"\| window \| nominal \| b=0.1,g=1,s=1 \| 0.0001 \|.*\| yes, hurts \|", critic
    )


# ---- the verdict rules -------------------------------------------------------------


def _iv(est: float, lo: float, hi: float) -> Interval:
    return Interval(est, lo, hi, 30)


def test_the_interval_rules() -> None:
    assert at_least(_iv(0.95, 0.91, 0.99), 0.9) is Verdict.HOLDS
    assert at_least(_iv(0.92, 0.85, 0.97), 0.9) is Verdict.CAVEAT
    assert at_least(_iv(0.80, 0.70, 0.89), 0.9) is Verdict.FAILS
    assert at_least(Interval(float("nan"), float("nan"), float("nan"), 0), 0.9) is Verdict.NO_DATA
    assert at_most(_iv(0.2, 0.1, 0.4), 0.5) is Verdict.HOLDS
    assert at_most(_iv(0.5, 0.4, 0.6), 0.5) is Verdict.CAVEAT
    assert at_most(_iv(0.8, 0.7, 0.9), 0.5) is Verdict.FAILS
    assert better(_iv(0.9, 0.8, 1.0), _iv(0.5, 0.4, 0.7)) is Verdict.HOLDS
    assert better(_iv(0.7, 0.6, 0.8), _iv(0.65, 0.55, 0.75)) is Verdict.CAVEAT
    assert better(_iv(0.5, 0.4, 0.6), _iv(0.65, 0.55, 0.75)) is Verdict.FAILS


def _group(
    learner: str, learns: int | None, variant: str = "window", seeds: int = 6
) -> GroupMetrics:
    runs = [synthetic_run(variant, learner, s, 8, learns) for s in range(seeds)]
    return compute_group(group_key(runs[0]), runs, b=500)


def _claim(metrics: Mapping[GroupKey, GroupMetrics], text: str) -> Verdict:
    return next(c.verdict for c in claim_rows(metrics) if text in c.claim)


def test_the_claims_hold_on_runs_built_to_hold_them_and_fail_on_the_others() -> None:
    fast, slow = _group("pfcbg", 1), _group("pfcbg", 5)
    q_never, q_learns = _group("q-learning", None), _group("q-learning", 1)
    ac_never = _group("actor-critic", None)
    held = {m.key: m for m in (fast, q_never, ac_never)}
    assert _claim(held, "within three trials") is Verdict.HOLDS
    assert _claim(held, 'q-learning: "could not choose') is Verdict.HOLDS
    assert _claim(held, "better than q-learning (window)") is Verdict.HOLDS
    assert _claim(held, "avoid the obstacle") is Verdict.NO_DATA  # no obstacle runs
    failed = {m.key: m for m in (slow, q_learns)}
    # five wrong trials before learning: not within three
    assert _claim(failed, "within three trials") is Verdict.FAILS
    assert _claim(failed, 'q-learning: "could not choose') is Verdict.FAILS
    assert _claim(failed, "better than q-learning (window)") is not Verdict.HOLDS
    # the paired difference is the claim's figure: PFC-BG's rate minus Q-learning's
    row = next(c for c in claim_rows(held) if "better than q-learning (window)" in c.claim)
    assert row.figure.estimate == pytest.approx(fast.success.estimate - q_never.success.estimate)
    assert row.figure.lo > 0.0
    assert compare(fast, q_never) is Match.WORSE
    assert compare(fast, _group("elimination", 1)) is Match.MATCHES
    lone = _group("elimination", 1, seeds=1)  # one seed shared: no paired interval
    assert compare(fast, lone) is Match.UNDECIDED
    q_lone = _group("q-learning", None, seeds=1)
    assert _claim({m.key: m for m in (fast, q_lone)}, "better than q-learning (window)") is (
        Verdict.UNDECIDED
    )
    obstacle = _group("pfcbg", 1, "obstacle")
    assert _claim({obstacle.key: obstacle}, "avoid the obstacle") is Verdict.HOLDS
    # the same on three seeds: too few to call it held
    few = _group("pfcbg", 1, "obstacle", seeds=3)
    assert _claim({few.key: few}, "avoid the obstacle") is Verdict.CAVEAT


def test_the_same_store_gives_the_same_figures(written: tuple[Path, str, ResultStore]) -> None:
    _, text, store = written
    again = build_report(store)
    # every interval of the claims and of the main tables, drawn afresh, as written
    for claim in again.claims:
        assert claim.figure.fmt(percent=claim.percent) in text
    for key, m in again.metrics.items():
        if key.part == "main":
            assert f"| {key.learner} | {m.runs} | {pct(m.success)} |" in text


def test_the_critic_question_is_not_decided_on_one_seed_a_point() -> None:
    metrics = {}
    for seeds in (1, 3):
        for alpha, learns in ((0.0001, 1), (0.1, None)):
            setting = Setting(alpha=alpha, beta=0.1, gamma=1.0, reward_scale=float(seeds))
            runs = [
                synthetic_run("window", "pfcbg", s, 6, learns, "sensitivity", setting=setting)
                for s in range(seeds)
            ]
            metrics[group_key(runs[0])] = compute_group(group_key(runs[0]), runs, b=500)
    rows = {r.setting: r for r in critic_rows(metrics)}
    one, three = rows["b=0.1,g=1,s=1"], rows["b=0.1,g=1,s=3"]
    assert not one.decided and not one.matters  # one shared seed: no interval
    assert three.decided and three.matters and not three.helps
    assert three.difference.hi < 0.0
    answer = "\n".join(critic_answer(list(rows.values()), []))
    assert "every time for the worse (1 more pairs have too few shared seeds" in answer
    only_one = "\n".join(critic_answer([one], []))
    assert "Whether the critic matters is not decided" in only_one
