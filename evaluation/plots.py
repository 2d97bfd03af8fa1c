"""The demo's pictures, drawn from decision logs (mission.flight_log) with matplotlib (Agg).

- ``trajectory_png``: episodes seen from above (north across, east down the page: the
  plan) and from the side (north across, altitude up: the elevation), on one north axis,
  with the scene's solids cut where the first track flew forward (the plan at that
  altitude, the elevation at that east).
- ``learning_curve_png``: decisions per episode for each learner; episodes that started
  in the goal (no decision asked) are marked apart on the axis and not joined into the
  curve; the decision budget (a timeout) is drawn.
- ``trials_png``: per state, the trial at which each learner first chose a correct
  action, against the paper's "within three trials".

The tracks are the logged poses (on the ground, after the take-off, after each decision,
at the outcome) joined by straight lines: the log holds one pose per event, not the path
in between.
"""

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only: no display on this machine or in CI

import matplotlib.pyplot as plt  # after the backend is chosen
from matplotlib.axes import Axes
from matplotlib.patches import Rectangle

from evaluation.trials import PAPER_TRIALS, TrialsSummary

Record = Mapping[str, Any]
KIND_COLOUR = {
    "wall": "0.65",
    "window": "tab:green",
    "door": "tab:brown",
    "pole": "tab:orange",
    "box": "0.45",
}
DPI = 110
CAP_TRIALS = 20  # the trials plot's axis ends here; longer bars are cut and labelled


def track_points(episode: Sequence[Record]) -> list[tuple[float, float, float]]:
    """(north, east, altitude) m of one episode's records, in order (see the module doc)."""
    points: list[tuple[float, float, float]] = []

    def add(pos: Sequence[float | None] | None) -> None:
        if pos is not None and None not in pos:
            n, e, d = (float(v) for v in pos if v is not None)
            points.append((n, e, -d))

    for r in episode:
        if r["kind"] in ("episode_start", "take_off", "episode"):
            add(r["pos_ned_m"])
        elif r["kind"] == "decision":
            add(r["after_pos_ned_m"])
    return points


def _draw_boxes(ax: Axes, rects: Sequence[tuple[float, float, float, float, str]]) -> None:
    for x0, y0, x1, y1, colour in rects:
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color=colour, lw=0, zorder=1))


def _scene_rects(
    scene: Record, alt_m: float, east_m: float
) -> tuple[list[Any], list[Any], list[Any]]:
    """The solids as rectangles: cut at ``alt_m`` (the plan, north x east), cut at
    ``east_m`` (the elevation, north x altitude) and seen from behind (east x altitude)."""
    plan, elevation, behind = [], [], []
    for obj in scene["objects"]:
        colour = KIND_COLOUR.get(obj["kind"], "0.5")
        for box in obj["boxes"]:
            (n0, e0, d0), (n1, e1, d1) = box["lo_ned_m"], box["hi_ned_m"]
            if -d1 <= alt_m <= -d0:
                plan.append((n0, e0, n1, e1, colour))
            if e0 <= east_m <= e1:
                elevation.append((n0, -d1, n1, -d0, colour))
            behind.append((e0, -d1, e1, -d0, colour))
    return plan, elevation, behind


def trajectory_png(
    path: Path,
    scene: Record,
    tracks: Sequence[tuple[str, Sequence[Record]]],
    title: str,
) -> Path:
    """Draw ``tracks`` ((label, one episode's records), ...) over ``scene`` (a
    ``flight_log.scene_record``) into ``path``; returns ``path``.

    Left: the plan (north across, east down the page, as seen from above with north to
    the right) and the elevation (north across, altitude up). Right: the decision plane
    seen from behind the vehicle (east across, altitude up), where the decisions move it.
    """
    fig = plt.figure(figsize=(11.0, 6.4))
    grid = fig.add_gridspec(2, 2, width_ratios=[1.5, 1.0])
    top = fig.add_subplot(grid[0, 0])
    side = fig.add_subplot(grid[1, 0], sharex=top)
    behind = fig.add_subplot(grid[:, 1])
    all_pts = [track_points(episode) for _, episode in tracks]
    first = all_pts[0] if all_pts else []
    # the solids are cut where the first track flew forward from: its last pose before it
    _, cut_e, cut_alt = first[-2] if len(first) >= 2 else (0.0, 0.0, 2.0)
    plan, elevation, back = _scene_rects(scene, cut_alt, cut_e)
    _draw_boxes(top, plan)
    _draw_boxes(side, elevation)
    _draw_boxes(behind, back)
    styles = (("-", "o", 4.0), ("--", "s", 3.0), (":", "^", 3.0))
    east_all = [p[1] for pts in all_pts for p in pts] or [0.0]
    alt_all = [p[2] for pts in all_pts for p in pts] or [2.0]
    for (label, episode), pts, (ls, marker, ms) in zip(tracks, all_pts, styles, strict=False):
        if not pts:
            continue
        summary = episode[-1] if episode and episode[-1]["kind"] == "episode" else {}
        text = f"{label}: {summary.get('outcome', '?')}, {summary.get('decisions', '?')} decisions"
        north = [p[0] for p in pts]
        east = [p[1] for p in pts]
        alt = [p[2] for p in pts]
        (line,) = top.plot(north, east, ls=ls, marker=marker, ms=ms, lw=1.2, label=text, zorder=3)
        side.plot(north, alt, ls=ls, marker=marker, ms=ms, lw=1.2, color=line.get_color(), zorder=3)
        # from behind: the decisions only (take-off pose to the last pose before the move)
        plane = pts[1:-1]
        behind.plot(
            [p[1] for p in plane],
            [p[2] for p in plane],
            ls=ls,
            marker=marker,
            ms=ms,
            lw=1.0,
            color=line.get_color(),
            zorder=3,
        )
        if plane:
            behind.plot(plane[0][1], plane[0][2], "*", ms=11, color=line.get_color(), zorder=4)
    pad_m = 1.0
    east_lim = (min(*east_all, cut_e - 1.0) - pad_m, max(*east_all, cut_e + 1.0) + pad_m)
    alt_top = max(*alt_all, cut_alt + 1.0) + pad_m
    top.set_xlim(-0.7, 5.7)
    top.set_ylim(east_lim[1], east_lim[0])  # east down the page
    top.set_ylabel("east, m")
    top.set_title("plan (from above)", fontsize=9)
    side.set_ylim(0.0, alt_top)
    side.set_ylabel("altitude, m")
    side.set_xlabel("north, m (the wall's near face at 3.5 m)")
    side.set_title("elevation (from the side)", fontsize=9)
    behind.set_xlim(*east_lim)
    behind.set_ylim(0.0, alt_top)
    behind.set_aspect("equal", adjustable="box")
    behind.set_xlabel("east, m")
    behind.set_ylabel("altitude, m")
    behind.set_title("the decisions, seen from behind (star: the first)", fontsize=9)
    for ax in (top, side, behind):
        ax.grid(True, lw=0.4, alpha=0.5, zorder=0)
    top.legend(fontsize=8, loc="lower right")
    fig.suptitle(title, fontsize=10)
    fig.text(
        0.01,
        0.01,
        f"solids cut at altitude {cut_alt:.2f} m (plan) and east {cut_e:+.2f} m (elevation);"
        " tracks: logged poses (start, take-off, after each decision, end) joined by"
        " straight lines",
        fontsize=7,
        color="0.35",
    )
    fig.tight_layout(rect=(0, 0.03, 1, 0.97))
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


STYLE = {  # PFC-BG thick; the oracle, the reference, a dotted line over everything
    "oracle": {"color": "k", "ls": ":", "lw": 1.3, "marker": "", "zorder": 6},
    "q-learning": {"color": "tab:orange", "ls": "-", "lw": 1.0, "marker": "o", "zorder": 3},
    "actor-critic": {"color": "tab:green", "ls": "-", "lw": 1.0, "marker": "o", "zorder": 3},
    "pfcbg": {"color": "tab:blue", "ls": "-", "lw": 2.0, "marker": "o", "zorder": 5},
}


def _style(name: str) -> dict[str, Any]:
    return STYLE.get(name, {"ls": "-", "lw": 1.0, "marker": "o", "zorder": 3})


def _draw_order(names: Sequence[str]) -> list[str]:
    return sorted(names, key=lambda n: _style(n)["zorder"])


def learning_curve_png(
    path: Path,
    runs: Mapping[str, Sequence[Record]],
    max_decisions: int,
    title: str,
) -> Path:
    """Decisions per episode for each learner (``runs``: name -> its ``episode`` summary
    records, in order) into ``path``; returns ``path``."""
    fig, ax = plt.subplots(figsize=(9.0, 5.0))
    for name in _draw_order(list(runs)):
        episodes = runs[name]
        xs = [int(r["episode"]) for r in episodes]
        ys = [math.nan if r["started_in_goal"] else float(r["decisions"]) for r in episodes]
        style = _style(name)
        (line,) = ax.plot(xs, ys, ms=3.0, label=name, **style)
        fails = [
            (x, y)
            for x, y, r in zip(xs, ys, episodes, strict=True)
            if r["outcome"] != "success" and not math.isnan(y)
        ]
        if fails:
            fx, fy = zip(*fails, strict=True)
            ax.plot(fx, fy, "x", color=line.get_color(), ms=7, mew=1.8, zorder=style["zorder"])
    goal_starts = sorted(
        {int(r["episode"]) for eps in runs.values() for r in eps if r["started_in_goal"]}
    )
    if goal_starts:
        ax.plot(
            goal_starts,
            [0.0] * len(goal_starts),
            "v",
            color="0.3",
            ms=8,
            clip_on=False,
            zorder=6,
            label="started in the goal: 0 decisions, not in the curves",
        )
    ax.axhline(max_decisions, color="0.4", ls="--", lw=1)
    ax.text(0.5, max_decisions + 1.0, f"decision budget ({max_decisions}): a timeout", fontsize=8)
    ax.set_xlabel("episode (a new scene each)")
    ax.set_ylabel("decisions in the episode")
    ax.set_ylim(0, max_decisions + 5)
    ax.set_title(title, fontsize=10)
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.plot([], [], "x", color="0.3", ms=7, mew=1.8, label="not a success (timeout, crash, lost)")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def trials_png(path: Path, summaries: Mapping[str, TrialsSummary], title: str) -> Path:
    """Per state, for each learner: the trial of the first correct choice (top) and the
    trials after which its greedy choice stayed correct (bottom), into ``path``."""
    states: list[str] = []
    for s in summaries.values():
        states += [t.state for t in s.states if t.state not in states]
    names = list(summaries)
    fig, (found_ax, learned_ax) = plt.subplots(2, 1, figsize=(9.0, 6.6), sharex=True)
    width = 0.8 / max(1, len(names))
    panels = (
        (found_ax, "found_at", "first correct choice, trial", "never"),
        (learned_ax, "learned_after", "greedy choice correct after, trials", "not yet"),
    )
    for ax, field, ylabel, missing in panels:
        values = [
            getattr(t, field)
            for s in summaries.values()
            for t in s.states
            if getattr(t, field) is not None
        ]
        cap = float(min(CAP_TRIALS, max([PAPER_TRIALS + 2, *values])) + 1)
        for i, name in enumerate(names):
            per_state = {t.state: getattr(t, field) for t in summaries[name].states}
            colour = _style(name).get("color")
            for k, state in enumerate(states):
                x = k + (i - (len(names) - 1) / 2) * width
                if state not in per_state:  # this learner never decided in the state
                    continue
                v = per_state[state]
                if v is None:  # drawn to the top, hatched: not within the run
                    ax.bar(x, cap, width=width, color="none", edgecolor=colour, hatch="///", lw=0.8)
                    continue
                ax.bar(x, min(max(v, 0.15), cap), width=width, color=colour)  # 0: a sliver
                if v > cap:  # clipped: its value written on it
                    ax.text(
                        x,
                        cap - 0.3,
                        str(v),
                        rotation=90,
                        fontsize=7,
                        ha="center",
                        va="top",
                        color="w",
                    )
        ax.axhline(PAPER_TRIALS, color="k", ls="--", lw=1)
        ax.set_ylim(0, cap)
        ax.set_ylabel(ylabel, fontsize=9)
        ax.grid(True, axis="y", lw=0.4, alpha=0.5)
        ax.set_title(
            f'dashed: the paper\'s "within three trials"; hatched: {missing} in the run;'
            " a bar cut at the top carries its value",
            fontsize=8,
        )
    handles = [Rectangle((0, 0), 1, 1, color=_style(n).get("color", "0.5")) for n in names]
    found_ax.legend(handles, names, fontsize=8, loc="upper left", ncol=len(names))
    learned_ax.set_xticks(range(len(states)), states)
    learned_ax.set_xlabel("state (the spec's window states; the search state is not scored)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path
