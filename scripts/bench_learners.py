"""Learning figures of every learner on the toy dilemma problem (pfcbg.toy).

Prints, per task (DOOR: 1-D, WINDOW: 2-D) and learner, over several seeds: the
success rate in the first and last block of episodes, the mean decisions per
episode in the last block, the states whose greedy action became correct and
stayed so, and the visits per state that took (the paper claims 'within three
trials'). Then a sweep of alpha and gamma for PFC-BG and for PFC-BG with its critic on
r(t+1) - r(t) (``--sweep-only``: the sweeps alone). Decisions per second are
printed for the mission layer's budget (informative only).

    .venv/bin/python scripts/bench_learners.py [--episodes N] [--seeds K]
"""

import argparse
import statistics
import time

from pfcbg.actions import Action
from pfcbg.learner import Transition
from pfcbg.pfc_bg import PfcbgConfig
from pfcbg.registry import available_learners, make_learner
from pfcbg.states import Task, correct_actions
from pfcbg.toy import BoxToy, ToyConfig, train

ALL = (Action.LEFT, Action.UP, Action.RIGHT, Action.DOWN)
SWEPT = ("pfcbg", "pfcbg-relative-critic")


def scored_states(rec, task):
    return sorted(
        (s for s in rec.visits if correct_actions(task, s, None) if s.name != "S8"),
        key=lambda s: s.value,
    )


def run(name, task, seeds, episodes, config=None):
    rows = []
    t0 = time.perf_counter()
    n_dec = 0
    for seed in range(seeds):
        lr = make_learner(name, task, seed=seed, config=config)
        rec = train(lr, BoxToy(ToyConfig(task=task), seed=1000 + seed), episodes)
        n_dec += sum(rec.decisions)
        block = max(1, episodes // 5)
        states = scored_states(rec, task)
        vtl = [rec.visits_to_learn(s) for s in states]
        rows.append(
            {
                "first": rec.outcomes[:block].count("success") / block,
                "last": rec.outcomes[-block:].count("success") / block,
                "dec": statistics.mean(rec.decisions[-block:]),
                "learned": sum(v is not None for v in vtl),
                "n_states": len(states),
                "vtl": [v for v in vtl if v is not None],
            }
        )
    dt = time.perf_counter() - t0
    return rows, n_dec / dt


def summary(rows):
    first = statistics.mean(r["first"] for r in rows)
    last = statistics.mean(r["last"] for r in rows)
    dec = statistics.mean(r["dec"] for r in rows)
    learned = sum(r["learned"] for r in rows)
    total = sum(r["n_states"] for r in rows)
    vtl = [v for r in rows for v in r["vtl"]]
    med = statistics.median(vtl) if vtl else float("nan")
    mx = max(vtl) if vtl else float("nan")
    within3 = sum(v <= 3 for v in vtl)
    return first, last, dec, learned, total, med, mx, within3


def long_run(episodes: int, seeds: int) -> None:
    """Success rate of default PFC-BG per fifth of a long run (its long-run drift)."""
    for task in (Task.DOOR, Task.WINDOW):
        for seed in range(seeds):
            lr = make_learner("pfcbg", task, seed=seed)
            rec = train(lr, BoxToy(ToyConfig(task=task), seed=1000 + seed), episodes)
            b = episodes // 5
            rates = [rec.outcomes[i : i + b].count("success") / b for i in range(0, 5 * b, b)]
            v_min = min(lr.V.values())
            print(
                f"{task.value} seed {seed}: success per {b} episodes "
                f"{' '.join(f'{x:.3f}' for x in rates)}; min V(s) {v_min:.0f}"
            )


def cost(n: int = 20000) -> None:
    """Microseconds per choose + learn of each learner on a fixed transition stream."""
    toy = BoxToy(ToyConfig(task=Task.WINDOW), seed=0)
    stream = []
    obs = toy.reset()
    while len(stream) < 500:
        a = Action.LEFT if obs.state.value % 2 else Action.UP
        nxt, outcome = toy.step(a)
        stream.append((obs, nxt, outcome == "success"))
        obs = toy.reset() if outcome else nxt
    print("\n== cost per choose + learn (window states, 4 actions)")
    for name in available_learners():
        lr = make_learner(name, Task.WINDOW, seed=0)
        lr.reset_episode(stream[0][0].reward)
        t0 = time.perf_counter()
        for i in range(n):
            o, nx, done = stream[i % len(stream)]
            a = lr.choose(o.state, ALL, measures=o.measures)
            lr.learn(Transition(o.state, a, nx.reward, nx.state, done=done))
        us = (time.perf_counter() - t0) / n * 1e6
        print(f"{name:24s} {us:6.1f} us")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=300)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument(
        "--long", type=int, default=0, help="also run default PFC-BG this many episodes"
    )
    ap.add_argument("--sweep-only", action="store_true", help="only the alpha x gamma sweeps")
    args = ap.parse_args()
    if args.long:
        long_run(args.long, args.seeds)
        return
    if not args.sweep_only:
        cost()
    print(f"episodes per run: {args.episodes}, seeds: {args.seeds}")
    header = (
        f"{'learner':24s} {'succ first':>10s} {'succ last':>9s} {'dec last':>8s} "
        f"{'learned':>8s} {'visits med':>10s} {'max':>5s} {'<=3':>5s} {'dec/s':>8s}"
    )
    for task in (Task.DOOR, Task.WINDOW):
        if args.sweep_only:
            sweep(task, args.seeds, args.episodes, header)
            continue
        print(f"\n== {task.value} toy ({'1-D' if task is Task.DOOR else '2-D'})")
        print(header)
        for name in available_learners():
            rows, rate = run(name, task, args.seeds, args.episodes)
            f, last, dec, learned, total, med, mx, w3 = summary(rows)
            print(
                f"{name:24s} {f:10.2f} {last:9.2f} {dec:8.1f} {learned:>3d}/{total:<4d} "
                f"{med:10.1f} {mx:5.0f} {w3:5d} {rate:8.0f}"
            )
        sweep(task, args.seeds, args.episodes, header)


def sweep(task: Task, seeds: int, episodes: int, header: str) -> None:
    """alpha x gamma for PFC-BG (V on r, Eq. 6) and for its critic on r(t+1) - r(t)."""
    for name in SWEPT:
        print(f"\n-- {name} sweep on the {task.value} toy (signal continuous, beta 0.1)")
        print(header)
        for alpha in (0.3, 0.1, 0.01, 0.001, 0.0001):
            for gamma in (1.0, 0.9, 0.5):
                cfg = PfcbgConfig(alpha=alpha, gamma=gamma)
                rows, rate = run(name, task, seeds, episodes, cfg)
                f, last, dec, learned, total, med, mx, w3 = summary(rows)
                label = f"alpha={alpha:g} gamma={gamma:g}"
                print(
                    f"{label:24s} {f:10.2f} {last:9.2f} {dec:8.1f} {learned:>3d}/{total:<4d} "
                    f"{med:10.1f} {mx:5.0f} {w3:5d} {rate:8.0f}"
                )


if __name__ == "__main__":
    main()
