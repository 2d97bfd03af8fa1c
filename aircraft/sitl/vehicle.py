"""SitlVehicle: one simulated PX4-like vehicle, run inside an asyncio event loop.

    async with SitlVehicle(SitlConfig(instance=1, speed_factor=5.0)) as vehicle:
        ...  # MAVSDK connects to udpin://0.0.0.0:14541

Threads: the event loop does all MAVLink I/O on the wall clock (heartbeats, streams,
acks, link-loss timers); one physics thread (aircraft.sitl.runner) owns the Simulator
and the Commander and advances simulated time paced by the speed factor. The loop
hands work to the physics thread as closures and never calls the simulator itself.
"""

import asyncio
import contextlib
import dataclasses
import gc
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from pymavlink.dialects.v20 import common as mavlink

from aircraft.errors import AircraftError
from aircraft.frames import Ned

# Imported here, in the importing (main) thread: importing the jsbsim extension first in a
# worker thread made the process crash at exit (SIGSEGV in about 1 run in 8).
from aircraft.simulator import SimConfig, Simulator
from aircraft.sitl.camera_component import CAMERA_COMPONENT_ID, CameraComponent, CameraConfig
from aircraft.sitl.commander import (
    Commander,
    Event,
    MavResult,
    Severity,
    StatusEvent,
    VehicleChanged,
)
from aircraft.sitl.errors import ParamError, SetpointDecodeError, SitlConfigError
from aircraft.sitl.geo import DEFAULT_HOME, GeoPoint, LocalFrame
from aircraft.sitl.links import Address, Encoder, LinkConfig, UdpLink
from aircraft.sitl.modes import FlightMode
from aircraft.sitl.offboard import (
    AttitudeFields,
    Pose,
    TargetFields,
    decode_attitude_target,
    decode_global_target,
    decode_target,
    thrust_body_from_frame,
)
from aircraft.sitl.params import (
    CONTROLLER_PARAMS,
    ParamChange,
    ParamStore,
    commander_param_specs,
    controller_param_specs,
    param_id_to_str,
)
from aircraft.sitl.runner import PhysicsRunner, check_speed_factor
from aircraft.sitl.scene_camera import SceneCamera, SceneCameraConfig
from aircraft.sitl.streams import (
    AUTOPILOT_VERSION,
    PROTOCOL_VERSION,
    MessageFactory,
    Snapshot,
    StreamSchedule,
    pack_protocol_version,
    time_boot_ms,
)
from aircraft.sitl.tlog import TlogWriter

log = logging.getLogger(__name__)

AUTOPILOT_COMPONENT_ID = 1
FORCE_ARM_MAGIC = 21196  # ARM_DISARM param2 that forces (PX4, MAVSDK kill/arm_force)
COMMAND_TIMEOUT_S = 1.5  # wall time a physics request may take before the ack says FAILED
STATUSTEXT_LEN = 50
STATUSTEXT_MAX_LEN = 200  # longer texts are cut (4 chunks)
# Rejected-setpoint STATUSTEXTs at most this often (wall s), so a flood cannot flood back.
REJECT_NOTICE_INTERVAL_S = 2.0

# MAV_CMD values handled by the autopilot.
CMD_NAV_RETURN_TO_LAUNCH = 20
CMD_NAV_LAND = 21
CMD_NAV_TAKEOFF = 22
CMD_DO_SET_MODE = 176
CMD_DO_FLIGHTTERMINATION = 185
CMD_DO_REPOSITION = 192
CMD_COMPONENT_ARM_DISARM = 400
CMD_GET_MESSAGE_INTERVAL = 510
CMD_SET_MESSAGE_INTERVAL = 511
CMD_REQUEST_MESSAGE = 512
CMD_REQUEST_PROTOCOL_VERSION = 519
CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520


@dataclass(frozen=True, slots=True)
class SitlPorts:
    """UDP ports. PX4 SITL instance N: API 14580+N -> 14540+N, GCS 18570+N -> 14550+N."""

    api_bind: int
    api_remote: int
    gcs_bind: int
    gcs_remote: int

    @classmethod
    def for_instance(cls, instance: int) -> "SitlPorts":
        return cls(14580 + instance, 14540 + instance, 18570 + instance, 14550 + instance)


@dataclass(frozen=True, slots=True)
class SitlConfig:
    instance: int = 0  # offsets the ports and the system id (1 + instance)
    ports: SitlPorts | None = None  # None: SitlPorts.for_instance(instance)
    bind_host: str = "127.0.0.1"
    remote_host: str = "127.0.0.1"
    home: GeoPoint = DEFAULT_HOME
    seed: int = 0
    speed_factor: float = 1.0  # simulated seconds per wall second
    log_dir: Path | None = None  # a .tlog of every packet in and out goes here
    scene_path: Path | None = None  # a sim_camera scene: rendered camera stream + collisions
    scene_camera: SceneCameraConfig | None = None  # how to render it (None: defaults)
    camera: CameraConfig | None = None  # camera component; None: only with a scene
    wind: Any = None  # aircraft.simulator.Wind or None
    sim_config: Any = None  # aircraft.simulator.SimConfig or None (defaults)
    chunk_s: float = 0.02  # simulated time per physics chunk (a multiple of 1/physics_hz)
    rates_hz: dict[int, float] | None = None  # stream rates per message id (None: defaults)
    param_overrides: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not 0 <= self.instance <= 200:
            raise SitlConfigError(f"instance must be in [0, 200], got {self.instance}")
        check_speed_factor(self.speed_factor)
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise SitlConfigError(f"seed must be a non-negative int, got {self.seed!r}")

    @property
    def sys_id(self) -> int:
        return 1 + self.instance

    @property
    def resolved_ports(self) -> SitlPorts:
        return self.ports if self.ports is not None else SitlPorts.for_instance(self.instance)


CollisionChecker = Callable[[Ned, float], str | None]


def _finite(value: float) -> bool:
    return isinstance(value, int | float) and math.isfinite(value)


class SitlVehicle:
    """See the module docstring. Start with ``await start()`` (or ``async with``)."""

    def __init__(
        self,
        config: SitlConfig | None = None,
        *,
        collision_checker: CollisionChecker | None = None,
    ) -> None:
        self.config = config if config is not None else SitlConfig()
        self.sys_id = self.config.sys_id
        self.local = LocalFrame(self.config.home)
        self._collision_checker = collision_checker
        self._factory = MessageFactory(self.local, self.sys_id)
        self._autopilot = Encoder(self.sys_id, AUTOPILOT_COMPONENT_ID)
        self._camera_encoder = Encoder(self.sys_id, CAMERA_COMPONENT_ID)
        self.camera = CameraComponent(self.config.camera) if self.config.camera else None
        self.scene_camera: SceneCamera | None = None
        self.params = ParamStore(commander_param_specs(self.sys_id))
        self._snapshot: Snapshot | None = None
        self._commander: Commander | None = None
        self._sim: Any = None  # the Simulator: touched in the physics thread only
        self._ctrl_cfg: Any = None
        self._runner: PhysicsRunner | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._links: list[UdpLink] = []
        self._schedules: dict[int, StreamSchedule] = {}
        self._tlog: TlogWriter | None = None
        self._main_task: asyncio.Task | None = None
        self._acks: asyncio.Queue | None = None
        self._heartbeat_now: asyncio.Event | None = None
        self._pending_events: list[Event] = []  # physics thread only
        self._stopped: asyncio.Event | None = None
        self._last_reject_notice_s = -math.inf
        self._statustext_id = 0
        self._param_tasks: set[asyncio.Task] = set()
        self._sim_waiters: list[tuple[float, asyncio.Future]] = []  # (sim time s, future)
        self.statustexts_sent: list[str] = []  # the last few, for diagnostics
        self.handler_errors = 0

    # ----- lifecycle ---------------------------------------------------------------------

    async def __aenter__(self) -> "SitlVehicle":
        await self.start()
        return self

    async def __aexit__(self, *exc_info: object) -> None:
        await self.stop()

    async def start(self) -> None:
        if self._main_task is not None:
            raise SitlConfigError("vehicle already started")
        self._loop = asyncio.get_running_loop()
        self._acks = asyncio.Queue()
        self._heartbeat_now = asyncio.Event()
        self._stopped = asyncio.Event()
        cfg = self.config
        if cfg.log_dir is not None:
            stamp = time.strftime("%Y%m%d-%H%M%S")
            self._tlog = TlogWriter(Path(cfg.log_dir) / f"sitl-{self.sys_id}-{stamp}.tlog")
        self._runner = PhysicsRunner(
            self._physics_setup,
            chunk_s=cfg.chunk_s,
            speed_factor=cfg.speed_factor,
            teardown=self._physics_teardown,
        )
        try:
            if cfg.scene_path is not None or cfg.scene_camera is not None:
                await self._start_scene_camera()
            await asyncio.to_thread(self._runner.start)
            ports = cfg.resolved_ports
            link_configs = [
                LinkConfig("api", cfg.bind_host, ports.api_bind, cfg.remote_host, ports.api_remote),
                LinkConfig("gcs", cfg.bind_host, ports.gcs_bind, cfg.remote_host, ports.gcs_remote),
            ]
            for lc in link_configs:
                link = UdpLink(lc, self._on_message)
                await link.start()
                self._links.append(link)
                self._schedules[id(link)] = StreamSchedule(cfg.rates_hz)
        except BaseException:
            await self._undo_start()
            raise
        self._main_task = asyncio.create_task(self._main(), name=f"sitl-{self.sys_id}")
        log.info(
            "SITL %d up: api %s -> %d, gcs %s -> %d, speed x%g",
            self.sys_id,
            self._links[0].local_address,
            ports.api_remote,
            self._links[1].local_address,
            ports.gcs_remote,
            cfg.speed_factor,
        )

    async def _undo_start(self) -> None:
        """Stop whatever a failed start() had started (idempotent pieces only)."""
        await self._shutdown_physics()
        for link in self._links:
            link.close()
        self._links.clear()
        if self.scene_camera is not None:
            await self.scene_camera.stop()
        if self._tlog is not None:
            self._tlog.close()

    async def _start_scene_camera(self) -> None:
        cfg = self.config
        scfg = cfg.scene_camera or SceneCameraConfig(Path(cfg.scene_path), seed=cfg.seed)
        camera = await asyncio.to_thread(SceneCamera, scfg)
        await camera.start()
        self.scene_camera = camera
        if self._collision_checker is None:
            self._collision_checker = camera.collision
        if self.camera is None:
            self.camera = CameraComponent(
                CameraConfig(
                    stream_uri=camera.url,
                    resolution_px=(scfg.width_px, scfg.height_px),
                    framerate_hz=scfg.frame_rate_hz,
                    hfov_deg=scfg.hfov_deg,
                )
            )

    async def stop(self) -> None:
        if self._main_task is None:
            return
        self._main_task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await self._main_task
        if self.scene_camera is not None:
            await self.scene_camera.stop()
        for task in list(self._param_tasks):
            task.cancel()
        for link in self._links:
            link.close()
        await self._shutdown_physics()
        if self._tlog is not None:
            self._tlog.close()
        self._main_task = None
        if self._stopped is not None:
            self._stopped.set()

    async def wait_stopped(self) -> None:
        if self._stopped is not None:
            await self._stopped.wait()

    async def _shutdown_physics(self) -> None:
        if self._runner is not None:
            self._runner.stop()
            await asyncio.to_thread(self._runner.join, 10.0)

    # ----- what others read --------------------------------------------------------------

    @property
    def snapshot(self) -> Snapshot | None:
        return self._snapshot

    @property
    def links(self) -> list[UdpLink]:
        return list(self._links)

    @property
    def api_address(self) -> Address:
        return self._links[0].local_address

    @property
    def gcs_address(self) -> Address:
        return self._links[1].local_address

    @property
    def tlog_path(self) -> Path | None:
        return None if self._tlog is None else self._tlog.path

    @property
    def runner(self) -> PhysicsRunner:
        if self._runner is None:
            raise SitlConfigError("vehicle not started")
        return self._runner

    def set_speed_factor(self, speed_factor: float) -> None:
        self.runner.set_speed_factor(speed_factor)

    async def sleep_sim(self, duration_s: float, timeout_s: float | None = None) -> None:
        """Wait until ``duration_s`` of simulated time has passed (timeout in wall s)."""
        snap = self._snapshot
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

    async def call_in_physics(self, fn: Callable[[], Any], timeout_s: float = 5.0) -> Any:
        """Run ``fn`` in the physics thread (where the Simulator lives) and return its result."""
        async with asyncio.timeout(timeout_s):
            return await asyncio.wrap_future(self.runner.submit(fn))

    # ----- physics thread ----------------------------------------------------------------

    def _physics_setup(self) -> Callable[[float], float]:
        cfg = self.config
        sim = Simulator(cfg.sim_config if cfg.sim_config is not None else SimConfig())
        state = sim.reset(seed=cfg.seed, wind=cfg.wind)
        self._sim = sim
        self._ctrl_cfg = sim.controller_config
        for spec in controller_param_specs(self._ctrl_cfg):
            self.params.add(spec)
        for name, value in cfg.param_overrides.items():
            try:
                self.params.set(name, value, force=True)
            except ParamError as exc:
                raise SitlConfigError(f"parameter override {name}={value}: {exc}") from exc
        self._apply_controller_params(sim)
        self.params.add_listener(self._on_param_change)
        commander = Commander(
            sim, self.params, self._queue_event, collision_checker=self._collision_checker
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

    def _physics_teardown(self) -> None:
        """Physics thread: close the simulator and drop every reference to it here."""
        sim = self._sim
        if sim is not None:
            sim.close()
        self._sim = None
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
        """Physics thread: publish the snapshot, then hand the queued events to the loop."""
        commander = self._commander
        if commander is None or commander.state is None:
            return
        self._snapshot = Snapshot(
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

    def _physics_call(self, fn: Callable[[Commander], Any]) -> Any:
        """A request closure: run against the commander, then publish what changed."""

        def run() -> Any:
            if self._commander is None:
                raise SitlConfigError("simulator not started")
            result = fn(self._commander)
            self._publish()
            return result

        return self.runner.submit(run)

    # ----- loop: background tasks ----------------------------------------------------------

    async def _main(self) -> None:
        async with asyncio.TaskGroup() as tg:
            tg.create_task(self._heartbeat_loop())
            tg.create_task(self._ack_loop())
            for link in self._links:
                tg.create_task(self._stream_loop(link))
            if self.scene_camera is not None:
                tg.create_task(self.scene_camera.run(lambda: self._snapshot))

    async def _heartbeat_loop(self) -> None:
        assert self._heartbeat_now is not None
        while True:
            try:
                self._send_heartbeats()
            except Exception:  # never let one bad heartbeat stop them all
                self.handler_errors += 1
                log.exception("sending heartbeats failed")
            self._heartbeat_now.clear()
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(1.0):
                    await self._heartbeat_now.wait()

    def _send_heartbeats(self) -> None:
        snap = self._snapshot
        if snap is not None:
            self._broadcast(self._factory.heartbeat(snap))
        if self.camera is not None:
            self._broadcast(self.camera.heartbeat(), encoder=self._camera_encoder)

    async def _stream_loop(self, link: UdpLink) -> None:
        schedule = self._schedules[id(link)]
        while True:
            now_s = time.monotonic()
            snap = self._snapshot
            for msg_id in schedule.due(now_s):
                if msg_id == 0 or snap is None:
                    continue  # HEARTBEAT has its own loop
                try:
                    msg = self._factory.build(msg_id, snap)
                    if msg is not None:
                        self._send(link, msg)
                except Exception:
                    self.handler_errors += 1
                    log.exception("building message %d failed", msg_id)
            delay_s = schedule.next_due_s(time.monotonic()) - time.monotonic()
            await asyncio.sleep(min(max(delay_s, 0.001), 0.1))

    async def _ack_loop(self) -> None:
        assert self._acks is not None
        while True:
            fut, link, addr, msg, command = await self._acks.get()
            result: MavResult
            try:
                async with asyncio.timeout(COMMAND_TIMEOUT_S):
                    result = await asyncio.wrap_future(fut)
                result = MavResult(int(result))
            except TimeoutError:
                log.warning("command %d timed out in the physics thread", command)
                result = MavResult.TEMPORARILY_REJECTED
            except Exception:
                self.handler_errors += 1
                log.exception("command %d failed", command)
                result = MavResult.FAILED
            try:
                self._ack(link, addr, msg, command, result)
            except Exception:
                self.handler_errors += 1
                log.exception("acking command %d failed", command)

    # ----- loop: sending -------------------------------------------------------------------

    def _pack(self, msg: mavlink.MAVLink_message, encoder: Encoder | None) -> bytes:
        packet = (encoder or self._autopilot).pack(msg)
        if self._tlog is not None:
            self._tlog.write(packet)
        return packet

    def _send(
        self,
        link: UdpLink,
        msg: mavlink.MAVLink_message,
        addr: Address | None = None,
        encoder: Encoder | None = None,
    ) -> None:
        link.send(self._pack(msg, encoder), addr)

    def _broadcast(self, msg: mavlink.MAVLink_message, encoder: Encoder | None = None) -> None:
        packet = self._pack(msg, encoder)
        for link in self._links:
            link.send(packet)

    def _ack(
        self,
        link: UdpLink,
        addr: Address,
        msg: mavlink.MAVLink_message,
        command: int,
        result: MavResult | int,
        encoder: Encoder | None = None,
    ) -> None:
        ack = mavlink.MAVLink_command_ack_message(
            command, int(result), 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )
        self._send(link, ack, addr, encoder)
        if encoder is None and self._heartbeat_now is not None:
            self._heartbeat_now.set()  # mode/arming telemetry updates at once

    def _statustext(self, severity: Severity, text: str) -> None:
        """Send to every link; over 50 characters in MAVLink 2 chunks (one id, chunk_seq
        0, 1, ...; a chunk shorter than 50, possibly empty, ends the text)."""
        raw = text.encode("ascii", errors="replace")[:STATUSTEXT_MAX_LEN]
        self.statustexts_sent = [*self.statustexts_sent[-49:], raw.decode("ascii")]
        if len(raw) <= STATUSTEXT_LEN:
            self._broadcast(mavlink.MAVLink_statustext_message(int(severity), raw, 0, 0))
            return
        self._statustext_id = self._statustext_id % 0xFFFF + 1
        chunks = [raw[i : i + STATUSTEXT_LEN] for i in range(0, len(raw), STATUSTEXT_LEN)]
        if len(chunks[-1]) == STATUSTEXT_LEN:
            chunks.append(b"")
        for seq, chunk in enumerate(chunks):
            self._broadcast(
                mavlink.MAVLink_statustext_message(int(severity), chunk, self._statustext_id, seq)
            )

    def _deliver_events(self, events: list[Event]) -> None:
        for event in events:
            if isinstance(event, StatusEvent):
                self._statustext(event.severity, event.text)
            elif isinstance(event, VehicleChanged) and self._heartbeat_now is not None:
                self._heartbeat_now.set()

    def _notice_rejected(self, text: str) -> None:
        now_s = time.monotonic()
        if now_s - self._last_reject_notice_s >= REJECT_NOTICE_INTERVAL_S:
            self._last_reject_notice_s = now_s
            self._statustext(Severity.WARNING, text)

    # ----- loop: receiving -----------------------------------------------------------------

    def _on_message(self, link: UdpLink, msg: mavlink.MAVLink_message, addr: Address) -> None:
        if self._tlog is not None:
            with contextlib.suppress(Exception):
                self._tlog.write(msg.get_msgbuf())
        handler = self._handlers.get(msg.get_type())
        if handler is None:
            return
        try:
            handler(self, link, msg, addr)
        except Exception:  # each handler is isolated: log it, keep flying
            self.handler_errors += 1
            log.exception("handler for %s failed", msg.get_type())

    def _for_me(
        self, msg: mavlink.MAVLink_message, component_id: int = AUTOPILOT_COMPONENT_ID
    ) -> bool:
        target_system = getattr(msg, "target_system", 0)
        target_component = getattr(msg, "target_component", 0)
        return target_system in (0, self.sys_id) and target_component in (0, component_id)

    def _pose(self) -> Pose:
        snap = self._snapshot
        if snap is None:
            return Pose(Ned(0.0, 0.0, 0.0), 0.0)
        return Pose(snap.state.pos_ned_m, snap.state.euler_rad.yaw)

    def _handle_heartbeat(
        self, link: UdpLink, msg: mavlink.MAVLink_heartbeat_message, addr: Address
    ) -> None:
        if msg.type == mavlink.MAV_TYPE_GCS and self._runner is not None:
            wall_s = time.monotonic()
            self._physics_call(lambda c: c.note_gcs_heartbeat(wall_s))

    def _handle_timesync(
        self, link: UdpLink, msg: mavlink.MAVLink_timesync_message, addr: Address
    ) -> None:
        if msg.tc1 == 0:
            reply = mavlink.MAVLink_timesync_message(time.monotonic_ns(), msg.ts1)
            self._send(link, reply, addr)

    def _handle_mission_request_list(
        self, link: UdpLink, msg: mavlink.MAVLink_mission_request_list_message, addr: Address
    ) -> None:
        if self._for_me(msg):
            reply = mavlink.MAVLink_mission_count_message(
                msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type
            )
            self._send(link, reply, addr)

    # -- offboard setpoints --

    def _offer_setpoint(self, decode: Callable[[], Any]) -> None:
        try:
            sp = decode()
        except SetpointDecodeError as exc:
            self._notice_rejected(f"Offboard setpoint rejected: {exc}")
            return
        wall_s = time.monotonic()
        self._physics_call(lambda c: c.offer_offboard_setpoint(sp, wall_s))

    def _handle_position_target_local(
        self,
        link: UdpLink,
        msg: mavlink.MAVLink_set_position_target_local_ned_message,
        addr: Address,
    ) -> None:
        if not self._for_me(msg):
            return
        fields = TargetFields(
            msg.type_mask,
            (msg.x, msg.y, msg.z),
            (msg.vx, msg.vy, msg.vz),
            msg.yaw,
            msg.yaw_rate,
        )
        self._offer_setpoint(lambda: decode_target(fields, msg.coordinate_frame, self._pose()))

    def _handle_position_target_global(
        self,
        link: UdpLink,
        msg: mavlink.MAVLink_set_position_target_global_int_message,
        addr: Address,
    ) -> None:
        if not self._for_me(msg):
            return
        fields = TargetFields(
            msg.type_mask, (0.0, 0.0, 0.0), (msg.vx, msg.vy, msg.vz), msg.yaw, msg.yaw_rate
        )
        self._offer_setpoint(
            lambda: decode_global_target(
                fields,
                msg.coordinate_frame,
                msg.lat_int,
                msg.lon_int,
                msg.alt,
                self._pose(),
                self.local,
            )
        )

    def _handle_attitude_target(
        self, link: UdpLink, msg: mavlink.MAVLink_set_attitude_target_message, addr: Address
    ) -> None:
        if not self._for_me(msg):
            return
        fields = AttitudeFields(
            msg.type_mask,
            tuple(msg.q),
            (msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate),
            msg.thrust,
            thrust_body_from_frame(msg.get_msgbuf()),
        )
        hover_thrust_norm = self.params.get_float("MPC_THR_HOVER")
        self._offer_setpoint(lambda: decode_attitude_target(fields, hover_thrust_norm))

    # -- parameters --

    def _param_value(self, name: str) -> mavlink.MAVLink_param_value_message:
        value, ptype = self.params.encoded(name)
        return mavlink.MAVLink_param_value_message(
            name.encode("ascii"), value, int(ptype), len(self.params), self.params.index_of(name)
        )

    def _handle_param_request_read(
        self, link: UdpLink, msg: mavlink.MAVLink_param_request_read_message, addr: Address
    ) -> None:
        if not self._for_me(msg):
            return
        try:
            if msg.param_index >= 0:
                name = self.params.name_at(msg.param_index)
            else:
                name = param_id_to_str(msg.param_id)
                self.params.spec(name)
        except ParamError as exc:
            log.info("PARAM_REQUEST_READ ignored: %s", exc)  # PX4 stays silent too
            return
        self._send(link, self._param_value(name), addr)

    def _handle_param_request_list(
        self, link: UdpLink, msg: mavlink.MAVLink_param_request_list_message, addr: Address
    ) -> None:
        if not self._for_me(msg):
            return
        task = asyncio.get_running_loop().create_task(self._send_param_list(link, addr))
        self._param_tasks.add(task)
        task.add_done_callback(self._param_tasks.discard)

    async def _send_param_list(self, link: UdpLink, addr: Address) -> None:
        for i, name in enumerate(self.params.names):
            self._send(link, self._param_value(name), addr)
            if i % 10 == 9:
                await asyncio.sleep(0.002)  # paced, like PX4, so a client's buffer keeps up

    def _handle_param_set(
        self, link: UdpLink, msg: mavlink.MAVLink_param_set_message, addr: Address
    ) -> None:
        if not self._for_me(msg):
            return
        name = param_id_to_str(msg.param_id)
        if name not in self.params:
            self._notice_rejected(f"Unknown parameter {name}")
            return
        try:
            change = self.params.set_encoded(name, msg.param_value, msg.param_type)
        except ParamError as exc:
            self._statustext(Severity.WARNING, f"Param rejected: {exc}")
            self._send(link, self._param_value(name), addr)  # the unchanged value
            return
        log.info("param %s: %s -> %s", name, change.old_value, change.new_value)
        self._broadcast(self._param_value(name))

    def _on_param_change(self, change: ParamChange) -> None:
        """Apply controller parameters (validated here, applied in the physics thread)."""
        entry = CONTROLLER_PARAMS.get(change.name)
        if entry is None or self._ctrl_cfg is None:
            return
        try:
            new_cfg = dataclasses.replace(self._ctrl_cfg, **{entry[0]: float(change.new_value)})
        except AircraftError as exc:
            raise ParamError(str(exc)) from exc
        self._ctrl_cfg = new_cfg
        sim = self._sim
        self.runner.submit(lambda: sim.set_controller_config(new_cfg))

    # -- commands --

    def _handle_command_long(
        self, link: UdpLink, msg: mavlink.MAVLink_command_long_message, addr: Address
    ) -> None:
        params = (
            msg.param1,
            msg.param2,
            msg.param3,
            msg.param4,
            msg.param5,
            msg.param6,
            msg.param7,
        )
        self._dispatch_command(link, msg, addr, msg.command, params, frame=None)

    def _handle_command_int(
        self, link: UdpLink, msg: mavlink.MAVLink_command_int_message, addr: Address
    ) -> None:
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
        self._dispatch_command(link, msg, addr, msg.command, params, frame=msg.frame)

    def _dispatch_command(
        self,
        link: UdpLink,
        msg: mavlink.MAVLink_message,
        addr: Address,
        command: int,
        p: tuple[float, ...],
        frame: int | None,
    ) -> None:
        if msg.target_system not in (0, self.sys_id):
            return
        target = msg.target_component
        if self.camera is not None and (
            target == CAMERA_COMPONENT_ID or (target == 0 and self.camera.handles(command, p[0]))
        ):
            snap = self._snapshot
            result, replies = self.camera.answer(
                command, p[0], 0 if snap is None else time_boot_ms(snap)
            )
            self._ack(link, addr, msg, command, result, encoder=self._camera_encoder)
            for reply in replies:
                self._send(link, reply, addr, encoder=self._camera_encoder)
            return
        if target not in (0, AUTOPILOT_COMPONENT_ID):
            return
        outcome = self._command_outcome(link, msg, addr, command, p, frame)
        if outcome is None:
            return  # already acked
        if isinstance(outcome, MavResult):
            self._ack(link, addr, msg, command, outcome)
            return
        assert self._acks is not None
        self._acks.put_nowait((outcome, link, addr, msg, command))

    def _command_outcome(
        self,
        link: UdpLink,
        msg: mavlink.MAVLink_message,
        addr: Address,
        command: int,
        p: tuple[float, ...],
        frame: int | None,
    ) -> Any:
        """A MavResult now, a future of one from the physics thread, or None if acked here."""
        if command == CMD_COMPONENT_ARM_DISARM:
            if not _finite(p[0]) or p[0] not in (0.0, 1.0):
                return MavResult.DENIED
            force = _finite(p[1]) and round(p[1]) == FORCE_ARM_MAGIC
            if p[0] == 1.0:
                return self._physics_call(lambda c: c.request_arm(force))
            return self._physics_call(lambda c: c.request_disarm(force))
        if command == CMD_DO_FLIGHTTERMINATION:
            if not _finite(p[0]):
                return MavResult.DENIED
            if p[0] < 0.5:
                return MavResult.ACCEPTED  # "terminate: off" is a no-op
            return self._physics_call(
                lambda c: c.request_disarm(force=True, reason="flight termination")
            )
        if command == CMD_NAV_TAKEOFF:
            alt_m = self._takeoff_altitude(p[6], frame)
            return self._physics_call(lambda c: c.request_takeoff(alt_m))
        if command == CMD_NAV_LAND:
            return self._physics_call(lambda c: c.request_land())
        if command == CMD_NAV_RETURN_TO_LAUNCH:
            return self._physics_call(lambda c: c.request_rtl())
        if command == CMD_DO_SET_MODE:
            if not all(_finite(v) for v in p[:3]) or not int(p[0]) & 1:
                return MavResult.DENIED  # PX4 modes need MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            main_mode, sub_mode = int(p[1]), int(p[2])
            mode = FlightMode.from_main_sub(main_mode, sub_mode)
            if mode is None:
                self._statustext(Severity.CRITICAL, f"Unknown mode {main_mode}/{sub_mode}")
                return MavResult.DENIED
            wall_s = time.monotonic()
            return self._physics_call(lambda c: c.request_mode(mode, wall_s))
        if command == CMD_DO_REPOSITION:
            target = self._reposition_target(p, frame)
            if target is None:
                return MavResult.DENIED
            pos_ned_m, yaw_rad = target
            return self._physics_call(lambda c: c.request_reposition(pos_ned_m, yaw_rad))
        if command == CMD_SET_MESSAGE_INTERVAL:
            if not (_finite(p[0]) and _finite(p[1])) or not self._factory.can_build(int(p[0])):
                return MavResult.DENIED
            self._schedules[id(link)].set_interval_us(int(p[0]), p[1])
            return MavResult.ACCEPTED
        if command == CMD_GET_MESSAGE_INTERVAL:
            if not _finite(p[0]):
                return MavResult.DENIED
            interval_s = self._schedules[id(link)].interval_s(int(p[0]))
            interval_us = -1 if interval_s is None else round(interval_s * 1e6)
            self._ack(link, addr, msg, command, MavResult.ACCEPTED)
            self._send(link, mavlink.MAVLink_message_interval_message(int(p[0]), interval_us), addr)
            return None
        if command in (
            CMD_REQUEST_MESSAGE,
            CMD_REQUEST_AUTOPILOT_CAPABILITIES,
            CMD_REQUEST_PROTOCOL_VERSION,
        ):
            if command == CMD_REQUEST_AUTOPILOT_CAPABILITIES:
                wanted = AUTOPILOT_VERSION
            elif command == CMD_REQUEST_PROTOCOL_VERSION:
                wanted = PROTOCOL_VERSION
            elif _finite(p[0]):
                wanted = int(p[0])
            else:
                return MavResult.DENIED
            return self._answer_request(link, msg, addr, command, wanted)
        return MavResult.UNSUPPORTED

    def _answer_request(
        self, link: UdpLink, msg: mavlink.MAVLink_message, addr: Address, command: int, wanted: int
    ) -> MavResult | None:
        snap = self._snapshot
        if snap is None or not self._factory.can_build(wanted):
            return MavResult.DENIED
        self._ack(link, addr, msg, command, MavResult.ACCEPTED)
        if wanted == PROTOCOL_VERSION:
            packet = pack_protocol_version(self.sys_id, AUTOPILOT_COMPONENT_ID, 0)
            if self._tlog is not None:
                self._tlog.write(packet)
            link.send(packet, addr)
        else:
            reply = self._factory.build(wanted, snap)
            if reply is not None:
                self._send(link, reply, addr)
        return None

    def _takeoff_altitude(self, param7: float, frame: int | None) -> float | None:
        """Height above home for NAV_TAKEOFF: NaN -> None (MIS_TAKEOFF_ALT).

        PX4 reads param7 as AMSL for COMMAND_LONG and for global COMMAND_INT frames;
        the relative-altitude frames (3, 6) give the height directly.
        """
        if not _finite(param7):
            return None
        if frame in (3, 6):
            return float(param7)
        return float(param7) - self.config.home.alt_amsl_m

    def _reposition_target(
        self, p: tuple[float, ...], frame: int | None
    ) -> tuple[Ned, float | None] | None:
        """DO_REPOSITION: p4 yaw deg (NaN: keep), p5/p6 lat/lon (deg, or degE7 in
        COMMAND_INT), p7 altitude (AMSL, or above home in frames 3/6); NaN keeps each."""
        here = self._pose().pos_ned_m
        lat, lon, alt = p[4], p[5], p[6]
        scale = 1e-7 if frame is not None else 1.0
        lat_ok = _finite(lat) and (frame is None or lat != 0)
        lon_ok = _finite(lon) and (frame is None or lon != 0)
        if not _finite(alt):
            alt_amsl_m = self.config.home.alt_amsl_m - here.down
        elif frame in (3, 6):
            alt_amsl_m = self.config.home.alt_amsl_m + alt
        else:
            alt_amsl_m = alt
        if lat_ok and lon_ok:
            lat_deg, lon_deg = lat * scale, lon * scale
            if abs(lat_deg) > 90 or abs(lon_deg) > 180:
                return None
            target = self.local.to_ned(lat_deg, lon_deg, alt_amsl_m)
        else:
            target = Ned(here.north, here.east, self.config.home.alt_amsl_m - alt_amsl_m)
        if any(abs(v) > 10_000.0 for v in target):
            return None
        yaw_rad = math.radians(p[3]) if _finite(p[3]) else None
        return target, yaw_rad

    _handlers: ClassVar[dict[str, Callable[..., None]]] = {
        "HEARTBEAT": _handle_heartbeat,
        "TIMESYNC": _handle_timesync,
        "COMMAND_LONG": _handle_command_long,
        "COMMAND_INT": _handle_command_int,
        "SET_POSITION_TARGET_LOCAL_NED": _handle_position_target_local,
        "SET_POSITION_TARGET_GLOBAL_INT": _handle_position_target_global,
        "SET_ATTITUDE_TARGET": _handle_attitude_target,
        "PARAM_REQUEST_READ": _handle_param_request_read,
        "PARAM_REQUEST_LIST": _handle_param_request_list,
        "PARAM_SET": _handle_param_set,
        "MISSION_REQUEST_LIST": _handle_mission_request_list,
    }
