"""The door task with s8 split by the cut side, beside the spec's s8: PFC-BG in-process.

Each learner seed k is a fresh PFC-BG flying ``--episodes`` default door scenes, scene
seeds ``k * 1000 + 1 ...`` (the study's convention), once with the spec's s8 and once
with ``split_door_s8`` (the learner sees S8_TOP / S8_BOTTOM): the same scenes, the same
learner seed. Printed per learner seed and in total: floor crashes, every outcome, the
success rate, decisions per episode, and how many scenes had s8 with its top cut (the
low starts, UP correct, as the split learner saw them), where the unsplit learner's one s8
preference is at risk; and which scenes the floor crashes were in.

Usage: .venv/bin/python scripts/bench_door_split.py [--seeds 5] [--episodes 50]
       [--processes 2]
"""

import argparse
import time
from collections import Counter

from mission.episode import EpisodeResult
from mission.sweep import RunJob, sweep
from pfcbg.states import DoorSplitS8, Task


def _line(label: str, results: list[EpisodeResult], top_scenes: int) -> str:
    n = len(results)
    outcomes = Counter(r.outcome.value for r in results)
    floor = sum(r.crash_reason == "floor" for r in results)
    wins = sum(r.success for r in results)
    decisions = sum(r.decisions for r in results) / n
    counts = " ".join(f"{k} {v}" for k, v in sorted(outcomes.items()))
    return (
        f"{label:24s} {n:4d} episodes  floor crashes {floor:3d}  success {wins / n:.3f}"
        f"  decisions/episode {decisions:5.2f}  ({counts}; s8-top scenes {top_scenes})"
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=5, help="learner seeds 0 .. n-1")
    p.add_argument("--episodes", type=int, default=50, help="episodes per learner seed")
    p.add_argument("--processes", type=int, default=2)
    args = p.parse_args()
    jobs = [
        RunJob(
            Task.DOOR,
            "pfcbg",
            learner_seed=k,
            scene_seeds=tuple(k * 1000 + e for e in range(1, args.episodes + 1)),
            split_door_s8=split,
        )
        for k in range(args.seeds)
        for split in (False, True)
    ]
    t0 = time.perf_counter()
    done = list(sweep(jobs, processes=args.processes))
    wall_s = time.perf_counter() - t0
    # the scenes whose s8 had its top cut: where the split learner saw S8_TOP
    top = {
        job.learner_seed: {
            s
            for s, r in zip(job.scene_seeds, results, strict=True)
            if any(d.state is DoorSplitS8.S8_TOP for d in r.trace)
        }
        for job, results in done
        if job.split_door_s8
    }
    total: dict[bool, list[EpisodeResult]] = {False: [], True: []}
    print(f"door, pfcbg, {args.seeds} learner seeds x {args.episodes} episodes, in-process")
    for job, results in done:
        name = "split s8" if job.split_door_s8 else "spec s8"
        n_top = len(top[job.learner_seed])
        print(_line(f"seed {job.learner_seed} {name}", results, n_top))
        floor = [
            s for s, r in zip(job.scene_seeds, results, strict=True) if r.crash_reason == "floor"
        ]
        if floor:
            low = sum(s in top[job.learner_seed] for s in floor)
            print(f"    floor crashes in scenes {floor}: {low} of them s8-top scenes")
        total[job.split_door_s8].extend(results)
    n_top = sum(len(s) for s in top.values())
    print(_line("all, spec s8", total[False], n_top))
    print(_line("all, split s8", total[True], n_top))
    print(f"wall {wall_s:.0f} s with {args.processes} processes")


if __name__ == "__main__":
    main()
