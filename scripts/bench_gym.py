"""Throughput through the Gymnasium API: simulated seconds per wall second on one core,
ours (pfcbg_uav/*-v0, in-process) beside PyFlyt's camera environment.

Ours: a random policy over the allowed actions (``info["action_mask"]``), one decision a
step, resets included; simulated time is the vehicle's clock from each reset's start (the
take-off counts) to the episode's end. PyFlyt: ``PyFlyt/QuadX-Hover-v4`` (PyBullet),
random actions, 40 agent steps per simulated second, resets included; "camera" is
``render_mode="rgb_array"`` (the drone's camera on) with the 640 x 480 camera image taken
through ``env.render()`` every step, as our image observation is; "no camera" beside it.

PyFlyt is not a dependency of the project (it pins numpy < 2): install it in a venv of its
own and name its interpreter, or the PyFlyt side is skipped with a message:

    python3.11 -m venv .venv-pyflyt && .venv-pyflyt/bin/pip install PyFlyt==0.29.0
    .venv/bin/python scripts/bench_gym.py --pyflyt-python .venv-pyflyt/bin/python

Usage: .venv/bin/python scripts/bench_gym.py [--seconds 30] [--task window] [--cpu 0]
"""

import argparse
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

PYFLYT_AGENT_HZ = 40  # QuadX-Hover-v4's default agent rate: one step is 1/40 s simulated
IMAGE_W_PX, IMAGE_H_PX = 640, 480


@dataclass(frozen=True)
class Throughput:
    name: str
    steps: int
    episodes: int
    wall_s: float
    sim_s: float
    step_wall_s: float  # of wall_s, in step() (and render())
    step_sim_s: float  # of sim_s, flown in step()
    cpu_s: float  # this process's CPU time over wall_s: below wall_s when the core is shared

    @property
    def real_time_factor(self) -> float:
        return self.sim_s / self.wall_s

    @property
    def step_real_time_factor(self) -> float:
        return self.step_sim_s / self.step_wall_s

    @property
    def cpu_real_time_factor(self) -> float:
        """Simulated seconds per CPU second: what a core of its own gives."""
        return self.sim_s / self.cpu_s

    def line(self) -> str:
        return (
            f"{self.name:44s} {self.steps:6d} steps {self.episodes:4d} episodes"
            f" {self.wall_s:6.1f} s wall: {self.steps / self.wall_s:8.1f} steps/s,"
            f" {self.sim_s:7.1f} s simulated, {self.real_time_factor:8.2f}x real time"
            f" ({self.step_real_time_factor:.2f}x in the steps alone);"
            f" {self.cpu_real_time_factor:8.2f}x per CPU second ({self.cpu_s / self.wall_s:.0%} of"
            " the core)"
        )


def pin_to_one_core(cpu: int) -> None:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {cpu})


def bench_ours(task: str, obs_type: str, seconds: float, seed: int) -> Throughput:
    import cv2
    import gymnasium

    import pfcbg_gym

    cv2.setNumThreads(1)  # one core: OpenCV's own threads off
    env = gymnasium.make(pfcbg_gym.ENV_IDS[task], obs_type=obs_type)
    rng = np.random.default_rng(seed)
    steps = episodes = 0
    sim_s = step_wall_s = step_sim_s = 0.0
    t0, c0 = time.perf_counter(), time.process_time()
    _, info = env.reset(seed=seed)
    while True:
        allowed = np.flatnonzero(info["action_mask"])
        before_s, w0 = info["time_s"], time.perf_counter()
        _, _, terminated, truncated, info = env.step(int(rng.choice(allowed)))
        step_wall_s += time.perf_counter() - w0
        step_sim_s += info["time_s"] - before_s
        steps += 1
        if terminated or truncated:
            episodes += 1
            sim_s += info["time_s"]  # the vehicle's clock starts at 0 on each reset
            if time.perf_counter() - t0 >= seconds:
                break
            _, info = env.reset()
    wall_s, cpu_s = time.perf_counter() - t0, time.process_time() - c0
    env.close()
    name = f"pfcbg_uav/{task.title()}-v0 obs {obs_type}"
    return Throughput(name, steps, episodes, wall_s, sim_s, step_wall_s, step_sim_s, cpu_s)


def bench_pyflyt(camera: bool, seconds: float, seed: int) -> Throughput:
    import gymnasium
    import PyFlyt.gym_envs  # noqa: F401  (registers PyFlyt/*)

    kwargs: dict[str, object] = {}
    if camera:
        kwargs = {"render_mode": "rgb_array", "render_resolution": (IMAGE_H_PX, IMAGE_W_PX)}
    env = gymnasium.make("PyFlyt/QuadX-Hover-v4", agent_hz=PYFLYT_AGENT_HZ, **kwargs)
    env.action_space.seed(seed)
    steps = episodes = 0
    step_wall_s = 0.0
    t0, c0 = time.perf_counter(), time.process_time()
    env.reset(seed=seed)
    while True:
        w0 = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if camera:
            image = env.render()
            assert image is not None and image.shape[:2] == (IMAGE_H_PX, IMAGE_W_PX)
        step_wall_s += time.perf_counter() - w0
        steps += 1
        if terminated or truncated:
            episodes += 1
            if time.perf_counter() - t0 >= seconds:
                break
            env.reset()
        elif time.perf_counter() - t0 >= 3 * seconds:  # a long episode: stop mid-way
            break
    wall_s, cpu_s = time.perf_counter() - t0, time.process_time() - c0
    env.close()
    label = "camera 640x480 via render()" if camera else "no camera"
    sim_s = steps / PYFLYT_AGENT_HZ
    name = f"PyFlyt/QuadX-Hover-v4 {label}"
    return Throughput(name, steps, episodes, wall_s, sim_s, step_wall_s, sim_s, cpu_s)


def pyflyt_results(args: argparse.Namespace) -> list[Throughput] | str:
    """PyFlyt's rows, in this interpreter if it has PyFlyt, else in ``--pyflyt-python``;
    a message instead when neither has it."""
    try:
        import PyFlyt  # noqa: F401
    except ImportError:
        pass
    else:
        return [bench_pyflyt(c, args.seconds, args.seed) for c in (True, False)]
    if args.pyflyt_python is None:
        return (
            "PyFlyt is not installed here; its side is skipped. To compare: "
            "python3.11 -m venv .venv-pyflyt && .venv-pyflyt/bin/pip install PyFlyt==0.29.0, "
            "then --pyflyt-python .venv-pyflyt/bin/python"
        )
    cmd = [
        str(args.pyflyt_python),
        str(Path(__file__).resolve()),
        "--pyflyt-only",
        "--seconds",
        str(args.seconds),
        "--seed",
        str(args.seed),
        "--cpu",
        str(args.cpu),
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=20 * args.seconds + 120)
    rows = [line for line in out.stdout.splitlines() if line.startswith("{")]
    if out.returncode != 0 or not rows:
        return f"the PyFlyt run failed (exit {out.returncode}): {out.stderr.strip()[-500:]}"
    return [Throughput(**json.loads(line)) for line in rows]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--seconds", type=float, default=30.0, help="wall seconds per row")
    p.add_argument("--task", default="window", choices=("window", "door", "obstacle"))
    p.add_argument("--obs", nargs="+", default=["image", "state"], help="our observation types")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--cpu", type=int, default=0, help="the core to run on")
    p.add_argument("--pyflyt-python", type=Path, default=None, help="an interpreter with PyFlyt")
    p.add_argument("--pyflyt-only", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args()
    pin_to_one_core(args.cpu)
    if args.pyflyt_only:  # the child run in PyFlyt's interpreter: JSON rows only
        for camera in (True, False):
            row = bench_pyflyt(camera, args.seconds, args.seed)
            print(json.dumps(row.__dict__))
        return 0
    ours = [bench_ours(args.task, o, args.seconds, args.seed) for o in args.obs]
    for row in ours:
        print(row.line())
    theirs = pyflyt_results(args)
    if isinstance(theirs, str):
        print(theirs)
        return 0
    for row in theirs:
        print(row.line())
    mine = next((r for r in ours if r.name.endswith("obs image")), ours[0])
    camera = theirs[0]
    print(
        f"{mine.name} / {camera.name}: {mine.real_time_factor / camera.real_time_factor:.0f}x"
        " the simulated seconds per wall second"
        f" ({mine.step_real_time_factor / camera.step_real_time_factor:.0f}x in the steps alone,"
        f" {mine.cpu_real_time_factor / camera.cpu_real_time_factor:.0f}x per CPU second)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
