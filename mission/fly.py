"""The fly command: ``pfcbg-fly TASK [options]`` (and scripts/fly_window.py, fly_door.py,
fly_obstacle.py, which call ``fly_task`` with their task).

    pfcbg-fly window --connect udpin://0.0.0.0:14540 --episodes 3      # a PX4 vehicle / the SITL
    pfcbg-fly window --connect udpin://0.0.0.0:14540 --camera rtsp://CAMERA_HOST:8554/cam
    pfcbg-fly window --in-process --episodes 50 --learner q-learning   # simulated time
    pfcbg-fly --help                                                   # the tasks
    pfcbg-fly obstacle --help                                          # a task's options

Every run writes its decision log under ``--log-dir`` (default ``runs/``, or
$PFCBG_LOG_DIR; mission.flight_log, docs/mission.md "Flight logs"):
``<UTC>-<task>-<learner>-seed<k>/decisions.jsonl`` and ``run.json``; ``--no-log`` writes none.

Over MAVSDK the vehicle must start on the ground at the task's start point, facing the
target; between episodes it flies back over the scene (``--return-alt``) and lands
there. A crash ends the run. ``--load``/``--save`` keep a learner across runs
(pfcbg.persistence: atomic, checksummed).
"""

import argparse
import asyncio
import sys
from pathlib import Path

from mission.episode import (
    Decision,
    DecisionCallback,
    EpisodeConfig,
    EpisodeResult,
    Observation,
    Outcome,
    run_episode,
)
from mission.errors import CameraError, MissionConfigError, MissionError
from mission.flight_log import FlightLog, default_log_dir
from mission.mavsdk_platform import MavsdkConfig, MavsdkPlatform
from mission.rerun_log import add_rerun_arguments, combine_logs, open_rerun
from mission.runs import RunLog, run_inprocess, summarise
from mission.vision.config import StereoCalibration
from pfcbg.errors import PfcbgError
from pfcbg.learner import Learner
from pfcbg.persistence import load_learner, save_learner
from pfcbg.registry import LearnerConfig, available_learners, make_learner
from pfcbg.states import Task

# Decision altitudes of the spec's default scenes (the door's is drawn per scene in
# [0.8, 2.5] m in-process; over MAVSDK give the real one with --altitude).
SPEC_HFOV_DEG = 60.0  # spec: tasks.md, the default camera
DEFAULT_ALT_M = {Task.WINDOW: 2.0, Task.DOOR: 1.5, Task.OBSTACLE: 1.5}


def route_mavsdk_logs() -> None:
    """Send MAVSDK's own log lines (its C++ core prints them to stdout) to Python's
    ``logging`` as logger "mavsdk", so that the scripts' output is theirs alone; with
    logging at WARNING, MAVSDK's debug and info lines are dropped."""
    import logging

    from mavsdk.logging import LogLevel, log_subscribe

    logger = logging.getLogger("mavsdk")
    levels = {
        LogLevel.DEBUG: logging.DEBUG,
        LogLevel.INFO: logging.INFO,
        LogLevel.WARN: logging.WARNING,
        LogLevel.ERROR: logging.ERROR,
    }

    def handler(level: LogLevel, message: str, file: str | None, line: int) -> bool:
        logger.log(levels.get(level, logging.INFO), "%s", message)
        return True  # handled: MAVSDK does not print it

    log_subscribe(handler)


def state_name(state: object) -> str:
    return getattr(state, "name", str(state))


def decision_line(episode: int, d: Decision, nxt: Observation) -> str:
    return (
        f"ep {episode:3d} dec {d.index + 1:2d}: {state_name(d.state):>5} -> {d.action.value:5}"
        f" (r {d.reward.continuous:8.1f}) -> {state_name(nxt.state):>5}"
        f"  t {nxt.time_s:6.1f} s{'' if d.settled else '  (not settled)'}"
    )


def decision_printer(episode: int) -> DecisionCallback:
    """An ``on_decision`` for ``run_episode`` that prints each decision of ``episode``."""

    def on_decision(d: Decision, nxt: Observation) -> None:
        print(decision_line(episode, d, nxt))

    return on_decision


def outcome_line(episode: int, r: EpisodeResult) -> str:
    why = f" ({r.crash_reason})" if r.crash_reason else ""
    return (
        f"ep {episode:3d} {r.learner}: {r.outcome.value.upper()}{why} after {r.decisions}"
        f" decisions, flight {r.flight_time_s:.1f} s"
    )


COMMAND = "pfcbg-fly"
TASK_SUMMARY = {
    Task.WINDOW: "centre on the green window frame, then fly through it",
    Task.DOOR: "centre on the door frame, then fly through it",
    Task.OBSTACLE: "pass the pole on its clearer side (needs a stereo camera)",
}


def parser(task: Task, prog: str | None = None) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=prog,
        description=f"Fly the {task.value} task with a learner (PFC-BG by default).",
    )
    p.add_argument(
        "--connect",
        default="udpin://0.0.0.0:14540",
        help="MAVSDK connection URL of the vehicle (default %(default)s)",
    )
    p.add_argument(
        "--camera",
        default=None,
        help="camera stream URL (default: discovered via the MAVLink camera protocol)",
    )
    p.add_argument(
        "--camera-latency-s",
        type=float,
        default=0.0,
        help="a VideoCapture camera's delay, vehicle seconds",
    )
    p.add_argument(
        "--right-camera",
        default=None,
        help="a stereo camera's right stream URL (--camera is then the left one; "
        "default: the vehicle's own right stream, if its camera advertises one)",
    )
    p.add_argument(
        "--stereo-fx-px", type=float, default=None, help="the rectified pair's focal length, px"
    )
    p.add_argument(
        "--stereo-baseline-m", type=float, default=0.15, help="stereo baseline, m (%(default)s)"
    )
    p.add_argument("--learner", default="pfcbg", choices=available_learners())
    p.add_argument("--episodes", type=int, default=1)
    p.add_argument(
        "--in-process",
        action="store_true",
        help="fly in-process in simulated time (the default scenes, no MAVSDK)",
    )
    p.add_argument(
        "--seed", type=int, default=0, help="learner seed; in-process also the first scene seed"
    )
    p.add_argument(
        "--altitude",
        type=float,
        default=None,
        help=f"decision altitude over MAVSDK, m (default {DEFAULT_ALT_M[task]})",
    )
    p.add_argument("--max-decisions", type=int, default=60)
    p.add_argument(
        "--return-alt",
        type=float,
        default=6.5,
        help="altitude to fly back to the start over the scene, m",
    )
    p.add_argument("--load", type=Path, default=None, help="load the learner from this file")
    p.add_argument(
        "--save", type=Path, default=None, help="save the learner here after each episode"
    )
    p.add_argument(
        "--any-fov",
        action="store_true",
        help="fly even if the camera announces another field of view than 60 deg",
    )
    p.add_argument("--quiet", action="store_true", help="outcomes only, no decision lines")
    p.add_argument(
        "--log-dir",
        type=Path,
        default=default_log_dir(),
        help="write the run's decision log in a folder of its own under this one "
        "(default %(default)s/, or $PFCBG_LOG_DIR)",
    )
    p.add_argument("--no-log", action="store_true", help="write no decision log")
    add_rerun_arguments(p)  # --rerun FILE.rrd, --rerun-connect [URL] (mission.rerun_log)
    return p


def open_log(
    task: Task, learner: Learner[LearnerConfig], args: argparse.Namespace, platform: str
) -> FlightLog | None:
    """The run's flight log under ``--log-dir`` (None with ``--no-log``); says where."""
    if args.no_log:
        return None
    options = {k: v for k, v in vars(args).items() if k not in ("log_dir", "no_log")}
    log = FlightLog.create(
        args.log_dir, task=task, learner=learner, platform=platform, config=options
    )
    print(f"decision log: {log.decisions_path}")
    return log


def _learner(task: Task, args: argparse.Namespace) -> Learner[LearnerConfig]:
    if args.load is not None:
        return load_learner(args.load, name=args.learner, task=task)
    return make_learner(args.learner, task=task, seed=args.seed)


async def fly_task(task: Task, argv: list[str] | None = None, prog: str | None = None) -> int:
    """Parse ``argv``, fly, print; the process exit status (0: no crash and no error)."""
    args = parser(task, prog).parse_args(argv)
    if args.episodes < 1:
        print("--episodes must be at least 1")
        return 2
    try:
        learner = _learner(task, args)
    except PfcbgError as exc:  # a --load file refused (pfcbg.persistence): one line, no trace
        print(f"{prog or COMMAND}: {exc}", file=sys.stderr)
        return 2
    if not args.in_process:
        route_mavsdk_logs()
    crashed = False
    try:
        if args.in_process:
            crashed = await _fly_in_process(task, learner, args)
        else:
            crashed = await _fly_mavsdk(task, learner, args)
    except (MissionError, PfcbgError, TimeoutError) as exc:  # PfcbgError: a --save refused
        print(f"mission error: {exc!r}")
        return 1
    return 1 if crashed else 0


async def _fly_in_process(
    task: Task, learner: Learner[LearnerConfig], args: argparse.Namespace
) -> bool:
    current = {"episode": 1}

    def on_decision(d: Decision, nxt: Observation) -> None:
        if not args.quiet:
            print(decision_line(current["episode"], d, nxt))

    def on_episode(k: int, r: EpisodeResult) -> None:
        print(outcome_line(k + 1, r))
        current["episode"] = k + 2
        if args.save is not None:
            save_learner(learner, args.save)

    seeds = range(args.seed, args.seed + args.episodes)
    log = open_log(task, learner, args, "in-process")
    rerun = open_rerun(task, args)
    try:
        results = await run_inprocess(
            task,
            learner,
            seeds,
            max_decisions=args.max_decisions,
            on_episode=on_episode,
            on_decision=on_decision,
            flight_log=combine_logs(log, rerun),
        )
    finally:
        if log is not None:
            log.close()
        if rerun is not None:
            rerun.close()
    print(summarise(results).line())
    return any(r.outcome is Outcome.CRASH for r in results)


async def _fly_mavsdk(
    task: Task, learner: Learner[LearnerConfig], args: argparse.Namespace
) -> bool:
    stereo = None
    if args.right_camera is not None:
        if args.camera is None or args.stereo_fx_px is None:
            raise MissionConfigError(
                "a stereo camera needs --camera (left), --right-camera and --stereo-fx-px"
            )
        stereo = StereoCalibration(args.stereo_fx_px, args.stereo_baseline_m)
    # Without --right-camera the obstacle task uses the vehicle's own stereo pair, if its
    # camera advertises one (m100-sitl --scene ... --stereo); else its first frame fails.
    alt_m = DEFAULT_ALT_M[task] if args.altitude is None else args.altitude
    config = MavsdkConfig(
        args.connect,
        camera_url=args.camera,
        camera_latency_s=args.camera_latency_s,
        right_camera_url=args.right_camera,
        stereo=stereo,
    )
    episode_config = EpisodeConfig(task, alt_m, max_decisions=args.max_decisions)
    results: list[EpisodeResult] = []
    log = open_log(task, learner, args, "mavsdk")
    rerun = open_rerun(task, args)
    try:
        logs = combine_logs(log, rerun)
        await _fly_episodes(learner, args, config, episode_config, results, logs)
    finally:
        if log is not None:
            log.close()
        if rerun is not None:
            rerun.close()
    print(summarise(results).line())
    return any(r.outcome is Outcome.CRASH for r in results)


async def _fly_episodes(
    learner: Learner[LearnerConfig],
    args: argparse.Namespace,
    config: MavsdkConfig,
    episode_config: EpisodeConfig,
    results: list[EpisodeResult],
    log: RunLog | None,
) -> None:
    """Connect and fly ``args.episodes`` episodes, appending each result to ``results``."""
    async with MavsdkPlatform(config) as platform:
        hfov = platform.camera_hfov_deg
        print(f"connected to {args.connect}; camera {platform.camera_url}, hfov {hfov} deg")
        if hfov is not None and abs(hfov - SPEC_HFOV_DEG) > 3.0 and not args.any_fov:
            # tau is a fraction of the image: at 90 deg the goal state allows 0.42 m of
            # sideways error at 3.5 m, more than the window's 0.3 m clearance.
            raise CameraError(
                f"the camera's field of view is {hfov:g} deg; the vision and the goal "
                f"tolerance assume {SPEC_HFOV_DEG:g} deg (pass --any-fov to fly anyway)"
            )
        for k in range(1, args.episodes + 1):
            on_decision = None if args.quiet else decision_printer(k)
            recorder = None if log is None else log.episode(k)
            result = await run_episode(platform, learner, episode_config, on_decision, recorder)
            results.append(result)
            print(outcome_line(k, result))
            if args.save is not None:
                save_learner(learner, args.save)
            if result.outcome is Outcome.CRASH:
                print("crashed: the run stops here")
                break
            await platform.return_to_start(args.return_alt)


def _usage() -> str:
    tasks = "\n".join(f"  {t.value:9s} {TASK_SUMMARY[t]}" for t in Task)
    return (
        f"usage: {COMMAND} TASK [options]\n\n"
        "Fly a task of the PFC-BG paper with a learner, over MAVSDK (a PX4 vehicle or\n"
        "m100-sitl) or in-process in simulated time (--in-process).\n\n"
        f"tasks:\n{tasks}\n\n"
        f"'{COMMAND} TASK --help' lists the options (connection and camera URLs, learner,\n"
        "episodes, altitude, persistence)."
    )


def main(argv: list[str] | None = None) -> int:
    """The ``pfcbg-fly`` console command: the task, then ``fly_task``'s options."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    names = ", ".join(t.value for t in Task)
    if not argv or argv[0].startswith("-"):
        print(
            f"{COMMAND}: the first argument must be the task ({names}); see --help", file=sys.stderr
        )
        return 2
    try:
        task = Task(argv[0])
    except ValueError:
        print(f"{COMMAND}: unknown task {argv[0]!r}; the tasks are {names}", file=sys.stderr)
        return 2
    return asyncio.run(fly_task(task, argv[1:], prog=f"{COMMAND} {task.value}"))


__all__ = [
    "EpisodeConfig",
    "decision_line",
    "decision_printer",
    "fly_task",
    "main",
    "outcome_line",
    "parser",
]
