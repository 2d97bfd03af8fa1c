"""The window mission demo: PFC-BG flies a simulated M100 through a window.

1. Over MAVSDK: starts a PX4-like SITL vehicle in this process (aircraft.sitl.SitlVehicle,
   JSBSim M100, MAVLink on loopback UDP, the window scene's camera streamed as MJPEG and
   discovered through the MAVLink camera protocol) at a speed factor of 5, connects
   MAVSDK 4 to it and flies the window task with PFC-BG for a few episodes, printing
   every decision; between episodes the vehicle flies back over the wall and lands at
   the start.
2. In-process, in simulated time: the same episode code over many seeded window scenes,
   PFC-BG against Q-learning and actor-critic (both on the basic reward R_b, as in the
   paper), and the hand-coded oracle for reference, printing success rate and
   decisions per episode in blocks.

Stops everything it started; exit status 0 only if no episode crashed, nothing failed,
and PFC-BG succeeded in at least 90 % of the in-process episodes.

Usage: pfcbg-demo [--sitl-episodes N] [--episodes N] [--seed N] (or ./dev demo, which runs
scripts/demo.py, or .venv/bin/python scripts/demo.py).
"""

import argparse
import asyncio
import logging
import tempfile
import time
from pathlib import Path

from aircraft.sitl.launch import launch_scene_vehicle
from mission.episode import EpisodeConfig, EpisodeResult, Outcome, run_episode
from mission.errors import MissionError
from mission.fly import decision_printer, outcome_line, route_mavsdk_logs
from mission.mavsdk_platform import MavsdkConfig, MavsdkPlatform
from mission.runs import run_inprocess, summarise
from mission.scenes import default_scene_text
from pfcbg.registry import make_learner
from pfcbg.states import Task
from sim_camera.scene import load_scene

DESCRIPTION = "The window mission demo: PFC-BG flies a simulated M100 through a window."
SPEED_FACTOR = 5.0
RETURN_ALT_M = 6.5  # over the 5 m wall
BASELINES = ("pfcbg", "q-learning", "actor-critic", "oracle")  # the oracle: the reference


async def fly_over_mavsdk(episodes: int, seed: int, scene_dir: Path) -> list[EpisodeResult]:
    scene_path = scene_dir / "window.toml"
    scene_path.write_text(default_scene_text(Task.WINDOW), encoding="utf-8")
    scene = load_scene(scene_path, seed=seed)
    opening = scene.opening()
    print(
        f"== 1. MAVSDK: SITL vehicle at x{SPEED_FACTOR:g}, window scene seed {seed}"
        f" (window centre {opening.centre_east_m:+.2f} m east, {opening.centre_height_m:.2f} m"
        f" high, 3.5 m ahead; decision altitude {scene.decision_alt_m} m)"
    )
    learner = make_learner("pfcbg", task=Task.WINDOW, seed=seed)
    results: list[EpisodeResult] = []
    async with launch_scene_vehicle(scene_path, seed=seed, speed_factor=SPEED_FACTOR) as launched:
        vehicle = launched.vehicle
        config = MavsdkConfig(launched.connect_url, bounds=scene.bounds)
        async with MavsdkPlatform(config) as platform:
            print(f"MAVSDK connected on {launched.connect_url}; camera {platform.camera_url}")
            for k in range(1, episodes + 1):
                wall0 = time.perf_counter()
                result = await run_episode(
                    platform,
                    learner,
                    EpisodeConfig(Task.WINDOW, scene.decision_alt_m),
                    on_decision=decision_printer(k),
                )
                results.append(result)
                snap = vehicle.snapshot
                if snap is None:  # only before the physics thread published its first state
                    raise MissionError("the SITL vehicle publishes no state")
                pos = snap.state.pos_ned_m
                print(
                    f"{outcome_line(k, result)}; {time.perf_counter() - wall0:.1f} s wall;"
                    f" vehicle at N {pos.north:.2f} E {pos.east:.2f} m"
                )
                if result.outcome is Outcome.CRASH:
                    break
                await platform.return_to_start(RETURN_ALT_M)
                print(f"   back at the start and landed ({time.perf_counter() - wall0:.1f} s wall)")
    print(summarise(results).line())
    return results


async def compare_in_process(
    episodes: int, seed: int, block: int
) -> dict[str, list[EpisodeResult]]:
    print(
        f"\n== 2. In-process, simulated time: {episodes} window scenes (seeds {seed}.."
        f"{seed + episodes - 1}), each learner from scratch, learning across the run"
    )
    runs: dict[str, list[EpisodeResult]] = {}
    for name in BASELINES:
        learner = make_learner(name, task=Task.WINDOW, seed=seed)
        wall0 = time.perf_counter()
        results = await run_inprocess(Task.WINDOW, learner, range(seed, seed + episodes))
        wall_s = time.perf_counter() - wall0
        runs[name] = results
        blocks = []
        for b in range(0, episodes, block):
            s = summarise(results[b : b + block])
            blocks.append(f"{s.success_rate:4.2f} / {s.mean_decisions:4.1f}")
        print(
            f"{name:13s} success / decisions per episode, blocks of {block}: " + " | ".join(blocks)
        )
        print(f"{'':13s} all: {summarise(results).line()}; {episodes / wall_s:.1f} episodes/s")
    return runs


async def run(argv: list[str] | None = None) -> int:
    """The demo; the process exit status."""
    ap = argparse.ArgumentParser(prog="pfcbg-demo", description=DESCRIPTION)
    ap.add_argument("--sitl-episodes", type=int, default=3)
    ap.add_argument("--episodes", type=int, default=40, help="in-process episodes per learner")
    ap.add_argument("--block", type=int, default=10)
    ap.add_argument("--seed", type=int, default=2)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    route_mavsdk_logs()  # MAVSDK's info lines to logging (dropped at WARNING)
    wall0 = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="pfcbg-demo-") as tmp:
            async with asyncio.timeout(60.0 * args.sitl_episodes + 60.0):
                sitl_results = await fly_over_mavsdk(args.sitl_episodes, args.seed, Path(tmp))
        runs = await compare_in_process(args.episodes, args.seed, args.block)
    except (MissionError, TimeoutError) as exc:
        print(f"demo failed: {exc!r}")
        return 1
    pfcbg = summarise(runs["pfcbg"])
    ok = (
        len(sitl_results) == args.sitl_episodes
        and not any(r.outcome is Outcome.CRASH for r in sitl_results)
        and pfcbg.success_rate >= 0.9
    )
    print(f"\n-- demo {'done' if ok else 'FAILED'} in {time.perf_counter() - wall0:.0f} s wall")
    return 0 if ok else 1


def main(argv: list[str] | None = None) -> int:
    """The ``pfcbg-demo`` console command."""
    return asyncio.run(run(argv))
