"""Do the in-process and the MAVSDK paths agree? The figures of issue 10, "The two paths agree".

For each task, the oracle over seeded scenes both ways (in-process, and over MAVSDK against a
SITL vehicle in this process at a speed factor): on how many scenes the state sequences are
equal, the flight time per decision and of the take-off both ways, and how far the rewards
of equal observations differ. Then PFC-BG and Q-learning over the window scenes: success
rate and mean decisions over MAVSDK against the in-process 95 % interval (bootstrap over
scenes). A fresh learner per path, seeded alike.

Usage: python scripts/bench_path_agreement.py [--window 30] [--door 10] [--obstacle 10]
       [--learner-scenes 30] [--learners pfcbg q-learning] [--speed-factor 10] [--first-seed 0]
"""

import argparse
import asyncio
import logging
import math
import time

from evaluation.path_agreement import (
    DEFAULT_SPEED_FACTOR,
    Comparison,
    FlightPath,
    compare,
    first_divergence,
    path_stats,
    quiet_mavsdk,
)
from pfcbg.states import Task


def _fmt_interval(interval: tuple[float, float], digits: int) -> str:
    return f"[{interval[0]:.{digits}f}, {interval[1]:.{digits}f}]"


def reward_gaps(c: Comparison) -> list[float]:
    """|r_mavsdk - r_inprocess| of every observation both paths saw in the same state
    sequence so far (the equal prefix of each scene)."""
    gaps: list[float] = []
    for a, b in zip(c.deterministic, c.mavsdk, strict=True):
        k = first_divergence(a, b)
        n = min(len(a.rewards), len(b.rewards)) if k is None else k
        gaps += [abs(x - y) for x, y in zip(a.rewards[:n], b.rewards[:n], strict=True)]
    return gaps


def print_oracle(c: Comparison, wall_s: float) -> None:
    inp, mav = c.stats(FlightPath.INPROCESS), c.stats(FlightPath.MAVSDK)
    same = c.same_states()
    differ = [
        f"{a.scene_seed}@{first_divergence(a, b)}"
        for a, b, eq in zip(c.deterministic, c.mavsdk, same, strict=True)
        if not eq
    ]
    gaps = reward_gaps(c)
    print(
        f"{c.task.value:8s} oracle  {len(same)} scenes: state sequences equal on {sum(same)}"
        f" ({c.same_states_rate():.0%}) against the deterministic platform, on"
        f" {sum(c.same_states(False))} against the default (noise on)"
        + (f"; differ (seed@observation): {' '.join(differ)}" if differ else "")
    )
    print(
        f"{'':17s}flight time per decision {inp.time_per_decision_s:.3f} s in-process,"
        f" {mav.time_per_decision_s:.3f} s MAVSDK ({(c.time_per_decision_ratio - 1) * 100:+.1f} %);"
        f" take-off {inp.mean_takeoff_s:.2f} / {mav.mean_takeoff_s:.2f} s"
    )
    exact = path_stats(c.deterministic)
    print(
        f"{'':17s}step length {inp.step_length_m * 100:.2f} +- {inp.step_length_sd_m * 100:.2f} cm"
        f" in-process ({exact.step_length_m * 100:.2f} +- {exact.step_length_sd_m * 100:.2f}"
        f" without noise), {mav.step_length_m * 100:.2f} +- {mav.step_length_sd_m * 100:.2f} cm"
        " MAVSDK"
    )
    print(
        f"{'':17s}success {inp.success_rate:.2f} / {mav.success_rate:.2f},"
        f" decisions {inp.mean_decisions:.2f} / {mav.mean_decisions:.2f};"
        f" |r gap| over equal prefixes: mean {sum(gaps) / max(len(gaps), 1):.4f},"
        f" max {max(gaps, default=math.nan):.4f} ({len(gaps)} observations); {wall_s:.0f} s wall"
    )


def print_learner(c: Comparison, wall_s: float) -> None:
    inp, mav = c.stats(FlightPath.INPROCESS), c.stats(FlightPath.MAVSDK)
    ok_success, ok_decisions = c.mavsdk_inside_inprocess_interval()
    print(
        f"{c.task.value:8s} {c.learner:11s} {inp.episodes} scenes:"
        f" success MAVSDK {mav.success_rate:.2f} vs in-process {inp.success_rate:.2f}"
        f" {_fmt_interval(inp.success_interval, 2)} ({'inside' if ok_success else 'OUTSIDE'});"
        f" decisions MAVSDK {mav.mean_decisions:.1f} vs in-process {inp.mean_decisions:.1f}"
        f" {_fmt_interval(inp.decisions_interval, 1)} ({'inside' if ok_decisions else 'OUTSIDE'})"
    )
    print(
        f"{'':21s}flight time per decision {inp.time_per_decision_s:.3f} / {mav.time_per_decision_s:.3f} s"
        f" ({(c.time_per_decision_ratio - 1) * 100:+.1f} %); same state sequences"
        f" {sum(c.same_states())}/{len(c.mavsdk)}; {wall_s:.0f} s wall"
    )


async def run(args: argparse.Namespace) -> None:
    first = args.first_seed
    for task, n in (
        (Task.WINDOW, args.window),
        (Task.DOOR, args.door),
        (Task.OBSTACLE, args.obstacle),
    ):
        if n <= 0:
            continue
        wall0 = time.perf_counter()
        c = await compare(task, "oracle", range(first, first + n), speed_factor=args.speed_factor)
        print_oracle(c, time.perf_counter() - wall0)
    for name in args.learners:
        if args.learner_scenes <= 0:
            break
        wall0 = time.perf_counter()
        seeds = range(first, first + args.learner_scenes)
        c = await compare(Task.WINDOW, name, seeds, speed_factor=args.speed_factor)
        print_learner(c, time.perf_counter() - wall0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--window", type=int, default=30, help="oracle window scenes")
    ap.add_argument("--door", type=int, default=10, help="oracle door scenes")
    ap.add_argument("--obstacle", type=int, default=10, help="oracle obstacle scenes")
    ap.add_argument("--learner-scenes", type=int, default=30, help="window scenes per learner")
    ap.add_argument("--learners", nargs="*", default=["pfcbg", "q-learning"])
    ap.add_argument("--speed-factor", type=float, default=DEFAULT_SPEED_FACTOR)
    ap.add_argument("--first-seed", type=int, default=0)
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    quiet_mavsdk()
    print(
        f"in-process vs MAVSDK (SITL in this process at x{args.speed_factor:g}), scene seeds"
        f" from {args.first_seed}; in-process figures first, then MAVSDK's"
    )
    asyncio.run(run(args))


if __name__ == "__main__":
    main()
