"""The physics-thread side of a SITL vehicle: the Simulator and the Commander, the
snapshot they publish, requests from the event loop, and waits on simulated time.

The Simulator lives in the physics thread (aircraft.sitl.runner): the loop never calls
it, it submits closures (``call``) and reads the published ``snapshot``. Events the
commander raises are queued here and handed to the loop after each chunk or request.
"""

import asyncio
import contextlib
import dataclasses
import gc
import time
from collections.abc import Callable
from typing import Any

from aircraft.errors import AircraftError
from aircraft.frames import Ned

# Imported here, in the importing (main) thread: importing the jsbsim extension first in a
# worker thread made the process crash at exit (SIGSEGV in about 1 run in 8).
from aircraft.simulator import SimConfig, Simulator
from aircraft.sitl.commander import CollisionChecker, Commander, Event
from aircraft.sitl.config import SitlConfig
from aircraft.sitl.errors import ParamError, SitlConfigError
from aircraft.sitl.offboard import Pose
from aircraft.sitl.params import CONTROLLER_PARAMS, ParamChange, ParamStore, controller_param_specs
from aircraft.sitl.runner import PhysicsRunner
from aircraft.sitl.streams import Snapshot


class PhysicsHost:
    """Owns the physics runner once ``create_runner`` is called (in the event loop);
    ``runner.start()`` then runs the setup in the physics thread."""

    def __init__(
        self,
        config: SitlConfig,
        params: ParamStore,
        deliver_events: Callable[[list[Event]], None],
        collision_checker: CollisionChecker | None = None,
    ) -> None:
        self.config = config
        self.params = params
        self._deliver_events = deliver_events  # called in the loop
        self.snapshot: Snapshot | None = None
        self.sim: Any = None  # the Simulator: touched in the physics thread only
        self._commander: Commander | None = None
        self._ctrl_cfg: Any = None
        # read when the physics thread starts: the vehicle may set it until then
        self.collision_checker = collision_checker
        self._runner: PhysicsRunner | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._pending_events: list[Event] = []  # physics thread only
        self._sim_waiters: list[tuple[float, asyncio.Future]] = []  # (sim time s, future)

    # ----- event loop ----------------------------------------------------------------------

    def create_runner(self) -> PhysicsRunner:
        self._loop = asyncio.get_running_loop()
        self._runner = PhysicsRunner(
            self._setup,
            chunk_s=self.config.chunk_s,
            speed_factor=self.config.speed_factor,
            teardown=self._teardown,
        )
        return self._runner

    @property
    def started(self) -> bool:
        return self._runner is not None

    @property
    def runner(self) -> PhysicsRunner:
        if self._runner is None:
            raise SitlConfigError("vehicle not started")
        return self._runner

    async def shutdown(self) -> None:
        if self._runner is not None:
            self._runner.stop()
            await asyncio.to_thread(self._runner.join, 10.0)

    def pose(self) -> Pose:
        """The latest published position and yaw (the origin before the first state)."""
        snap = self.snapshot
        if snap is None:
            return Pose(Ned(0.0, 0.0, 0.0), 0.0)
        return Pose(snap.state.pos_ned_m, snap.state.euler_rad.yaw)

    def call(self, fn: Callable[[Commander], Any]) -> Any:
        """A request closure: run against the commander, then publish what changed.
        Returns the runner's concurrent future of ``fn``'s result."""

        def run() -> Any:
            if self._commander is None:
                raise SitlConfigError("simulator not started")
            result = fn(self._commander)
            self._publish()
            return result

        return self.runner.submit(run)

    async def call_in_physics(self, fn: Callable[[], Any], timeout_s: float) -> Any:
        async with asyncio.timeout(timeout_s):
            return await asyncio.wrap_future(self.runner.submit(fn))

    async def sleep_sim(self, duration_s: float, timeout_s: float | None) -> None:
        snap = self.snapshot
        if snap is None:
            raise SitlConfigError("vehicle not started")
        if timeout_s is None:
            timeout_s = duration_s / self.runner.speed_factor * 3.0 + 5.0
        fut = asyncio.get_running_loop().create_future()
        entry = (snap.state.time_s + duration_s, fut)
        self._sim_waiters.append(entry)
        try:
            async with asyncio.timeout(timeout_s):
                await fut
        finally:
            with contextlib.suppress(ValueError):
                self._sim_waiters.remove(entry)

    def _wake_sim_waiters(self, sim_s: float) -> None:
        for until_s, fut in list(self._sim_waiters):
            if sim_s >= until_s and not fut.done():
                fut.set_result(None)

    def on_param_change(self, change: ParamChange) -> None:
        """ParamStore listener: apply controller parameters (validated here, in the
        caller's thread; applied in the physics thread)."""
        entry = CONTROLLER_PARAMS.get(change.name)
        if entry is None or self._ctrl_cfg is None:
            return
        try:
            new_cfg = dataclasses.replace(self._ctrl_cfg, **{entry[0]: float(change.new_value)})
        except AircraftError as exc:
            raise ParamError(str(exc)) from exc
        self._ctrl_cfg = new_cfg
        sim = self.sim
        self.runner.submit(lambda: sim.set_controller_config(new_cfg))

    # ----- physics thread ------------------------------------------------------------------

    def _setup(self) -> Callable[[float], float]:
        cfg = self.config
        sim = Simulator(cfg.sim_config if cfg.sim_config is not None else SimConfig())
        state = sim.reset(seed=cfg.seed, wind=cfg.wind)
        self.sim = sim
        self._ctrl_cfg = sim.controller_config
        for spec in controller_param_specs(self._ctrl_cfg):
            self.params.add(spec)
        for name, value in cfg.param_overrides.items():
            try:
                self.params.set(name, value, force=True)
            except ParamError as exc:
                raise SitlConfigError(f"parameter override {name}={value}: {exc}") from exc
        self._apply_controller_params(sim)
        self.params.add_listener(self.on_param_change)
        commander = Commander(
            sim, self.params, self._queue_event, collision_checker=self.collision_checker
        )
        self._commander = commander
        commander.tick(state, time.monotonic())
        chunk_s = cfg.chunk_s

        def step(wall_s: float) -> float:
            new_state = sim.step(chunk_s)
            commander.tick(new_state, wall_s)
            self._publish()
            return new_state.time_s

        self._publish()
        return step

    def _teardown(self) -> None:
        """Close the simulator and drop every reference to it here."""
        sim = self.sim
        if sim is not None:
            sim.close()
        self.sim = None
        if self._commander is not None:
            self._commander.sim = None  # type: ignore[assignment]
        del sim
        gc.collect()

    def _apply_controller_params(self, sim: Any) -> None:
        updates = {
            field_name: self.params.get_float(name)
            for name, (field_name, _, _) in CONTROLLER_PARAMS.items()
            if name in self.params
        }
        if updates:
            self._ctrl_cfg = dataclasses.replace(self._ctrl_cfg, **updates)
            sim.set_controller_config(self._ctrl_cfg)

    def _queue_event(self, event: Event) -> None:
        self._pending_events.append(event)

    def _publish(self) -> None:
        """Publish the snapshot, then hand the queued events to the loop."""
        commander = self._commander
        if commander is None or commander.state is None:
            return
        self.snapshot = Snapshot(
            commander.state,
            commander.mode,
            commander.armed,
            commander.crashed,
            commander.landed_state,
            time.monotonic(),
        )
        waiters = self._sim_waiters
        if waiters and self._loop is not None:
            sim_s = commander.state.time_s
            if any(sim_s >= until_s for until_s, _ in list(waiters)):
                with contextlib.suppress(RuntimeError):
                    self._loop.call_soon_threadsafe(self._wake_sim_waiters, sim_s)
        if self._pending_events and self._loop is not None:
            events, self._pending_events = self._pending_events, []
            with contextlib.suppress(RuntimeError):  # loop closed during shutdown
                self._loop.call_soon_threadsafe(self._deliver_events, events)
