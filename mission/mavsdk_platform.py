"""The MAVSDK platform: any PX4 vehicle (the project's SITL or a real one) and its camera.

    async with MavsdkPlatform(MavsdkConfig("udpin://0.0.0.0:14540")) as platform:
        result = await run_episode(platform, learner, EpisodeConfig(Task.WINDOW, 2.0))
        await platform.return_to_launch()

Flying a real vehicle is the same code with its connection URL (e.g.
``serial:///dev/ttyUSB0:921600`` or ``udpin://0.0.0.0:14540`` on the companion computer)
and, if its camera does not announce itself through the MAVLink camera protocol, the
camera's URL (``rtsp://...``, ``udp://...``; anything ``cv2.VideoCapture`` opens).

- Actions: offboard ``set_velocity_body`` (FRD, yaw rate 0) for the step, then zero
  velocity; settled is ``mission.settle``'s verdict on telemetry (``position_velocity_ned``
  and ``attitude_euler``, requested at ``telemetry_hz``), as on the in-process platform.
- The vehicle's clock: ``attitude_euler.timestamp_us`` (ATTITUDE.time_boot_ms: simulated
  time on the SITL). Step durations, settle times and flight times are in it, so they
  mean the same at any SITL speed factor, which no one tells the platform: the wall
  clock only guards the waits, with timeouts from the clock's observed pace
  (``VehicleClock``).
- The forward move: offboard ``set_position_ned`` along the line (``ForwardMove``), its
  setpoint led by the vehicle's own position gain (the parameter MPC_XY_P, read on connect).
- Crash: the vehicle disarming by itself while flying (PX4 and the SITL disarm on a
  crash), or a "crash" STATUSTEXT; out of bounds: the optional ``bounds`` box.
- Frames: ``mission.frame_source`` (the SITL's stream by simulated time, or a reader
  thread on ``cv2.VideoCapture``). A stereo camera is two streams: given
  (``right_camera_url`` and its ``stereo`` calibration), or, when the task needs a pair
  and none is given, discovered: the camera component's video streams named "left" and
  "right" (VIDEO_STREAM_INFORMATION, stream ids 1 and 2), the baseline from the
  parameter ``CAM_STEREO_B_M`` and fx from the streams' hfov and width, as the SITL
  with a stereo scene camera advertises them (docs/mission.md).
"""

import asyncio
import collections
import contextlib
import functools
import json
import math
import time
from collections.abc import Awaitable, Callable, Coroutine
from dataclasses import dataclass
from typing import Any, ParamSpec, Protocol, TypeVar

from aircraft.frames import Ned
from mission import settle
from mission.errors import (
    CameraError,
    CommandRefusedError,
    ManoeuvreIncompleteError,
    MissionConfigError,
    MissionError,
    NotConnectedError,
    PlatformTimeout,
    StereoUnavailableError,
    VehicleCrashedError,
)
from mission.frame_source import FrameSource, open_frame_source
from mission.manoeuvres import (
    DEFAULT_STEP,
    ForwardMove,
    StepConfig,
    check_altitude,
    check_forward_distance,
    step_velocity_frd,
)
from mission.platform import ActionReport, FlightStatus, Frames
from mission.vision.config import StereoCalibration
from pfcbg.actions import Action
from sim_camera.protocol import (
    CAMERA_COMPONENT_ID,
    LEFT_STREAM_NAME,
    RIGHT_STREAM_NAME,
    STEREO_BASELINE_PARAM,
)

MAV_CMD_REQUEST_MESSAGE = 512
VIDEO_STREAM_INFORMATION_ID = 269
POS_XY_GAIN_PARAM = "MPC_XY_P"  # PX4's horizontal position gain, 1/s: the forward move's lead
_ORIGIN = Ned(0.0, 0.0, 0.0)  # the takeoff point
_AT_REST_NED_MPS = Ned(0.0, 0.0, 0.0)
_UNKNOWN_VEL_NED_MPS = Ned(math.inf, 0.0, 0.0)  # no sample yet: never calm
T = TypeVar("T")
_Params = ParamSpec("_Params")
# The wall-clock guards of VehicleClock: GUARD_FACTOR times the vehicle time a wait takes,
# at the vehicle's observed pace, plus GUARD_MARGIN_S.
PACE_WINDOW_S = 5.0  # the pace is observed over the last this many wall seconds of stamps
PACE_MIN_SPAN_S = 0.5  # stamps spanning less wall time than this: no pace yet (taken as 1)
MIN_PACE = 0.05  # the slowest pace a guard assumes (m100-sitl's lowest speed factor)
GUARD_FACTOR = 2.0
GUARD_MARGIN_S = 5.0


class VehicleClock:
    """The vehicle's clock (its telemetry stamps) against the wall clock: wall-clock guards
    for waits timed on the vehicle's clock.

    The platform times every wait on the vehicle's own stamps; the wall clock only guards
    a wait against a vehicle gone silent. The guard for something that takes D s of
    vehicle time is ``GUARD_FACTOR * D / pace + GUARD_MARGIN_S`` wall seconds, the pace
    (vehicle seconds per wall second) observed over the last PACE_WINDOW_S and taken in
    [MIN_PACE, 1]: never faster than real time, since a fast SITL may slow down and a
    guard that is too long only waits longer for a silent vehicle; 1 until observed.
    """

    def __init__(self, wall_clock: Callable[[], float] = time.monotonic) -> None:
        self._wall_clock = wall_clock
        self._stamps: collections.deque[tuple[float, float]] = collections.deque()  # wall, vehicle

    def note(self, vehicle_s: float) -> None:
        """A telemetry stamp (vehicle s), received now."""
        wall_s = self._wall_clock()
        stamps = self._stamps
        stamps.append((wall_s, vehicle_s))
        while len(stamps) > 2 and wall_s - stamps[1][0] >= PACE_WINDOW_S:
            stamps.popleft()

    def pace(self) -> float | None:
        """Vehicle seconds per wall second over the window (None: not observed long enough)."""
        if len(self._stamps) < 2:
            return None
        (wall0_s, vehicle0_s), (wall1_s, vehicle1_s) = self._stamps[0], self._stamps[-1]
        if wall1_s - wall0_s < PACE_MIN_SPAN_S:
            return None
        return (vehicle1_s - vehicle0_s) / (wall1_s - wall0_s)

    def wall_per_vehicle_s(self) -> float:
        """Wall seconds per vehicle second at the observed pace (1 until observed): e.g.
        how far apart in wall time the vehicle's samples come."""
        pace = self.pace()
        return 1.0 if pace is None or pace <= 0.0 else 1.0 / pace

    def wall_timeout_s(self, vehicle_s: float) -> float:
        """The wall-clock guard of a wait that takes ``vehicle_s`` of vehicle time."""
        pace = self.pace()
        pace = 1.0 if pace is None else min(max(pace, MIN_PACE), 1.0)
        return GUARD_FACTOR * vehicle_s / pace + GUARD_MARGIN_S


class Bounds(Protocol):
    """Where the vehicle may fly (a ``sim_camera.scene.Bounds``, which this module may not
    import: it flies a real PX4)."""

    def contains(self, pos_ned_m: Ned) -> bool: ...


@dataclass(frozen=True)
class MavsdkConfig:
    """How to reach the vehicle and its camera, and how long to wait for it.

    The same for a real vehicle and for a SITL at any speed factor: the platform keeps
    time by the vehicle's stamps (``VehicleClock``). ``bounds`` is any object with
    ``contains(pos_ned_m)`` (a ``sim_camera.scene.Bounds``), or None for no bounds.
    """

    connect_url: str = "udpin://0.0.0.0:14540"
    camera_url: str | None = None  # None: discover it through the MAVLink camera protocol
    camera_latency_s: float = 0.0  # of a VideoCapture camera (vehicle seconds)
    # A stereo camera as two streams (left = camera_url, right = right_camera_url) of a
    # rectified pair with this calibration; both or neither.
    right_camera_url: str | None = None
    stereo: StereoCalibration | None = None
    stereo_pair_tolerance_s: float = 0.02  # left and right stamps at most this apart
    step: StepConfig = DEFAULT_STEP
    telemetry_hz: float = 50.0
    connect_timeout_s: float = 20.0
    command_timeout_s: float = 10.0
    bounds: Bounds | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.connect_url, str) or "://" not in self.connect_url:
            raise MissionConfigError(
                f"connect_url must look like udpin://0.0.0.0:14540, got {self.connect_url!r}"
            )
        if self.camera_url is not None and (
            not isinstance(self.camera_url, str) or not self.camera_url.strip()
        ):
            raise MissionConfigError(
                f"camera_url must be a URL or a device, got {self.camera_url!r}"
            )
        for name in ("telemetry_hz", "connect_timeout_s", "command_timeout_s"):
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, int | float)
                or not (math.isfinite(v) and v > 0)
            ):
                raise MissionConfigError(f"MavsdkConfig.{name} must be positive, got {v!r}")
        if (self.right_camera_url is None) != (self.stereo is None):
            raise MissionConfigError("a stereo camera needs both right_camera_url and stereo")
        if self.stereo is not None and not isinstance(self.stereo, StereoCalibration):
            raise MissionConfigError("MavsdkConfig.stereo must be a StereoCalibration")
        if self.right_camera_url is not None and self.camera_url is None:
            raise MissionConfigError("a stereo camera needs camera_url (the left stream) too")
        if self.bounds is not None and not callable(getattr(self.bounds, "contains", None)):
            raise MissionConfigError("MavsdkConfig.bounds needs a contains(pos_ned_m) method")


def _vehicle_call(
    fn: Callable[_Params, Awaitable[T]],
) -> Callable[_Params, Coroutine[Any, Any, T]]:
    """Turn what MAVSDK raises (ActionError, OffboardError, ...) and timeouts into the
    mission's CommandRefusedError and PlatformTimeout, naming the call. (The Anys are
    what an ``async def`` is: a coroutine's yield and send types.)"""

    @functools.wraps(fn)
    async def call(*args: _Params.args, **kwargs: _Params.kwargs) -> T:
        try:
            return await fn(*args, **kwargs)
        except MissionError:
            raise
        except TimeoutError as exc:
            raise PlatformTimeout(f"{fn.__name__}: the vehicle did not answer in time") from exc
        except Exception as exc:
            if type(exc).__module__.startswith("mavsdk"):
                raise CommandRefusedError(f"{fn.__name__}: {exc}") from exc
            raise

    return call


class MavsdkPlatform:
    """A ``mission.platform.Platform`` over ``mavsdk.asyncio``; use ``async with``."""

    in_simulated_time = False

    def __init__(self, config: MavsdkConfig | None = None) -> None:
        self.config = MavsdkConfig() if config is None else config
        if not isinstance(self.config, MavsdkConfig):
            raise MissionConfigError("MavsdkPlatform needs a MavsdkConfig")
        self._mav: Any = None
        self._system: Any = None
        self._tasks: list[asyncio.Task[None]] = []
        self._source: FrameSource | None = None
        self._right_source: FrameSource | None = None
        self._sample = asyncio.Event()
        self._attitude_sample = asyncio.Event()  # one per attitude stamp: the settle's clock
        self._pos: Ned | None = None
        self._vel: Ned | None = None
        self._euler_deg: tuple[float, float, float] | None = None
        self._rates = settle.AttitudeRates()  # roll and pitch rates, as in-process
        self._flight_mode: object = None  # MAVSDK's FlightMode, as the last heartbeat said
        self._time_s: float | None = None
        self._clock = VehicleClock()  # the guards' pace, from the same stamps
        self.pos_xy_gain_per_s: float | None = None  # the vehicle's MPC_XY_P, read on connect
        self._armed = False
        self._flying = False  # between our takeoff and our land: a disarm then is a crash
        self._crash_reason = ""
        self._frame_after_s = -math.inf
        self.camera_url: str | None = None
        self.camera_hfov_deg: float | None = None  # as the camera announced it, if it did
        # VIDEO_STREAM_INFORMATION fields by stream id, as the camera announced them
        self.video_streams: dict[int, dict[str, Any]] = {}
        self.right_camera_url: str | None = self.config.right_camera_url
        self._stereo: StereoCalibration | None = self.config.stereo
        self.statustexts: list[str] = []

    # ---- lifecycle -------------------------------------------------------------------
    async def __aenter__(self) -> "MavsdkPlatform":
        try:
            await self.connect()
        except BaseException:
            await self.close()
            raise
        return self

    async def __aexit__(self, *exc_info: object) -> None:
        await self.close()

    @_vehicle_call
    async def connect(self) -> None:
        from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
        from mavsdk.asyncio.plugins.action import ActionAsync
        from mavsdk.asyncio.plugins.offboard import OffboardAsync
        from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

        cfg = self.config
        self._mav = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        await self._mav.add_any_connection(cfg.connect_url)
        system = await self._mav.first_autopilot(timeout_s=cfg.connect_timeout_s)
        if system is None:
            raise PlatformTimeout(
                f"no autopilot on {cfg.connect_url} within {cfg.connect_timeout_s} s"
            )
        self._system = system
        self.telemetry = TelemetryAsync(system)
        self.action = ActionAsync(system)
        self.offboard = OffboardAsync(system)
        async with asyncio.timeout(cfg.command_timeout_s):
            await self.telemetry.set_rate_position_velocity_ned(cfg.telemetry_hz)
            await self.telemetry.set_rate_attitude_euler(cfg.telemetry_hz)
        self.pos_xy_gain_per_s = await self._param_float(POS_XY_GAIN_PARAM)
        await self._wait_armable(cfg.connect_timeout_s)
        self._tasks = [
            asyncio.create_task(self._follow_position(), name="mission-position"),
            asyncio.create_task(self._follow_attitude(), name="mission-attitude"),
            asyncio.create_task(self._follow_armed(), name="mission-armed"),
            asyncio.create_task(self._follow_statustext(), name="mission-statustext"),
            asyncio.create_task(self._follow_flight_mode(), name="mission-flight-mode"),
        ]
        await self._wait_for(
            lambda: self._pos is not None and self._time_s is not None,
            cfg.connect_timeout_s,
            "telemetry",
        )
        url = cfg.camera_url or await self.discover_camera_url()
        self.camera_url = url
        self._source = await open_frame_source(
            url, lambda: self._time_s or 0.0, cfg.camera_latency_s
        )
        if cfg.right_camera_url is not None:
            self._right_source = await open_frame_source(
                cfg.right_camera_url, lambda: self._time_s or 0.0, cfg.camera_latency_s
            )

    async def discover_stereo(self) -> None:
        """Open the vehicle's own right stream: the camera's stream named "right" beside the
        "left" one we read, its baseline from CAM_STEREO_B_M, fx from hfov and width."""
        if not self.video_streams:
            with contextlib.suppress(TimeoutError):
                await self._request_stream_uri(min(self.config.connect_timeout_s, 3.0))
        by_name = {str(f.get("name", "")): f for f in self.video_streams.values()}
        left, right = by_name.get(LEFT_STREAM_NAME), by_name.get(RIGHT_STREAM_NAME)
        if left is None or right is None or left.get("uri") != self.camera_url:
            raise StereoUnavailableError(
                "this camera is mono: the obstacle task needs a stereo pair"
            )
        width_px, hfov_deg = float(right.get("resolution_h", 0)), float(right.get("hfov", 0))
        if not (width_px > 0 and 0 < hfov_deg < 180):
            raise StereoUnavailableError("the right stream announces no width or field of view")
        try:
            baseline_m = await self._param_float(STEREO_BASELINE_PARAM)
        except (CommandRefusedError, PlatformTimeout) as exc:
            raise StereoUnavailableError(f"stereo camera without {exc}") from exc
        # The pinhole relation of a rectified pair: fx = (W / 2) / tan(hfov / 2).
        fx_px = (width_px / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        url = str(right["uri"])
        self._right_source = await open_frame_source(
            url, lambda: self._time_s or 0.0, self.config.camera_latency_s
        )
        self.right_camera_url = url
        self._stereo = StereoCalibration(fx_px, float(baseline_m))

    async def _param_float(self, name: str) -> float:
        """The vehicle's float parameter ``name``; CommandRefusedError if it has none,
        PlatformTimeout if it does not answer."""
        from mavsdk.asyncio.plugins.param import ParamAsync

        timeout_s = self.config.command_timeout_s
        try:
            async with asyncio.timeout(timeout_s):
                return float(await ParamAsync(self._system).get_param_float(name))
        except TimeoutError as exc:
            raise PlatformTimeout(f"{name}: the vehicle did not answer in {timeout_s} s") from exc
        except Exception as exc:  # MAVSDK's ParamError: the vehicle has no such parameter
            raise CommandRefusedError(f"{name}: {exc}") from exc

    async def _wait_armable(self, timeout_s: float) -> None:
        health = self.telemetry.subscribe_health()
        try:
            async with contextlib.aclosing(health), asyncio.timeout(timeout_s):
                async for h in health:
                    if h.is_global_position_ok and h.is_home_position_ok and h.is_armable:
                        return
        except TimeoutError as exc:
            raise PlatformTimeout(f"the vehicle did not become armable in {timeout_s} s") from exc

    async def close(self) -> None:
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        self._tasks = []
        for source in (self._source, self._right_source):
            if source is not None:
                await source.close()
        self._source = self._right_source = None
        if self._mav is not None:
            self._mav.destroy()
            self._mav = None

    async def discover_camera_url(self) -> str:
        """The video stream URI of the vehicle's camera (MAVLink camera protocol)."""
        from mavsdk.asyncio.plugins.camera import CameraAsync

        timeout_s = self.config.connect_timeout_s
        with contextlib.suppress(TimeoutError):
            return await self._request_stream_uri(min(timeout_s, 3.0))
        # No answer to our request: wait for MAVSDK's camera plugin to learn the stream.
        camera = CameraAsync(self._system)
        try:
            async with asyncio.timeout(timeout_s):
                while True:
                    cams = await camera.camera_list()
                    for cam in cams.cameras:
                        info = await camera.get_video_stream_info(cam.component_id)
                        if info.settings.uri:
                            hfov = info.settings.horizontal_fov_deg
                            self.camera_hfov_deg = float(hfov) if hfov > 0 else None
                            uri: str = info.settings.uri
                            return uri
                    await asyncio.sleep(0.5)
        except TimeoutError as exc:
            raise PlatformTimeout("no camera announced a video stream: pass its URL") from exc

    async def _request_stream_uri(self, timeout_s: float) -> str:
        """REQUEST_MESSAGE(VIDEO_STREAM_INFORMATION, all streams) to the camera component;
        the first stream's URI. Every stream's fields land in ``video_streams``."""
        from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync, MavlinkMessage

        direct = MavlinkDirectAsync(self._system)
        fields = {
            "target_system": 0,  # broadcast: the vehicle's camera answers
            "target_component": CAMERA_COMPONENT_ID,
            "command": MAV_CMD_REQUEST_MESSAGE,
            "confirmation": 0,
            "param1": VIDEO_STREAM_INFORMATION_ID,
            **{f"param{i}": 0 for i in range(2, 8)},  # param2 0: every stream
        }
        cmd = MavlinkMessage(
            message_name="COMMAND_LONG",
            target_system_id=0,
            target_component_id=CAMERA_COMPONENT_ID,
            fields_json=json.dumps(fields),
        )
        stream = direct.subscribe_message("VIDEO_STREAM_INFORMATION")
        try:
            async with contextlib.aclosing(stream), asyncio.timeout(timeout_s):
                sender = asyncio.create_task(direct.send_command(cmd))
                try:
                    async for msg in stream:
                        fields = json.loads(msg.fields_json)
                        if not fields.get("uri", ""):
                            continue
                        self.video_streams[int(fields.get("stream_id", 1))] = fields
                        if len(self.video_streams) >= int(fields.get("count", 1)):
                            break  # else the other streams' messages follow
                finally:
                    sender.cancel()
                    with contextlib.suppress(asyncio.CancelledError, Exception):
                        await sender
        except TimeoutError:
            if not self.video_streams:
                raise
            # Fewer streams than announced arrived: use what did.
        if not self.video_streams:
            raise CameraError("the camera's stream information ended")
        first = self.video_streams[min(self.video_streams)]
        hfov = first.get("hfov", 0)
        self.camera_hfov_deg = float(hfov) if hfov else None
        return str(first["uri"])

    # ---- telemetry -------------------------------------------------------------------
    def _notify(self) -> None:
        self._sample.set()
        self._sample = asyncio.Event()

    async def _follow_position(self) -> None:
        async for pv in self.telemetry.subscribe_position_velocity_ned():
            p, v = pv.position, pv.velocity
            self._pos = Ned(p.north_m, p.east_m, p.down_m)
            self._vel = Ned(v.north_m_s, v.east_m_s, v.down_m_s)
            self._notify()

    async def _follow_attitude(self) -> None:
        async for a in self.telemetry.subscribe_attitude_euler():
            t_s = a.timestamp_us * 1e-6
            new_stamp = self._time_s is None or t_s > self._time_s
            self._rates.update(t_s, a.roll_deg, a.pitch_deg)  # from successive samples
            self._euler_deg = (a.roll_deg, a.pitch_deg, a.yaw_deg)
            self._time_s = t_s
            self._clock.note(t_s)
            if new_stamp:
                self._attitude_sample.set()
                self._attitude_sample = asyncio.Event()
            self._notify()

    async def _follow_armed(self) -> None:
        async for armed in self.telemetry.subscribe_armed():
            if self._armed and not armed and self._flying and not self._crash_reason:
                self._crash_reason = self._last_crash_text() or "disarmed in flight"
            self._armed = bool(armed)
            self._notify()

    async def _follow_statustext(self) -> None:
        async for st in self.telemetry.subscribe_status_text():
            self.statustexts.append(st.text)
            del self.statustexts[:-50]
            if self._flying and "crash" in st.text.lower() and not self._crash_reason:
                self._crash_reason = st.text
            self._notify()

    async def _follow_flight_mode(self) -> None:
        async for mode in self.telemetry.subscribe_flight_mode():
            self._flight_mode = mode
            self._notify()

    def _last_crash_text(self) -> str:
        return next((t for t in reversed(self.statustexts) if "crash" in t.lower()), "")

    async def _next_sample(self, wall_timeout_s: float) -> None:
        async with asyncio.timeout(wall_timeout_s):
            await self._sample.wait()

    async def _wait_for(
        self, predicate: Callable[[], bool], wall_timeout_s: float, what: str
    ) -> None:
        try:
            async with asyncio.timeout(wall_timeout_s):
                while not predicate():
                    await self._sample.wait()
        except TimeoutError as exc:
            raise PlatformTimeout(
                f"waiting for {what}: no answer in {wall_timeout_s:.1f} s"
            ) from exc

    async def _wait_for_sample(
        self, predicate: Callable[[], bool], wall_timeout_s: float, what: str
    ) -> None:
        """Until ``predicate`` holds on an attitude sample (judged once per stamp of the
        vehicle's clock, with the position sent before it: as in-process, once per sample)."""
        try:
            async with asyncio.timeout(wall_timeout_s):
                while not predicate():
                    await self._attitude_sample.wait()
        except TimeoutError as exc:
            raise PlatformTimeout(
                f"waiting for {what}: no answer in {wall_timeout_s:.1f} s"
            ) from exc

    def _wall(self, vehicle_s: float) -> float:
        """A wall-clock guard for something that takes ``vehicle_s`` of vehicle time."""
        return self._clock.wall_timeout_s(vehicle_s)

    def _now_s(self) -> float:
        return self._time_s if self._time_s is not None else 0.0

    def _motion(self) -> settle.MotionSample:
        """The latest sample for mission.settle; a part not received yet counts as moving."""
        vel = self._vel if self._vel is not None else _UNKNOWN_VEL_NED_MPS
        return self._rates.sample(self._now_s(), vel)

    def _calm(self) -> bool:
        return settle.is_calm(self._motion(), self.config.step)

    # ---- the Platform protocol ---------------------------------------------------------
    @property
    def stereo_calibration(self) -> StereoCalibration | None:
        """Given in the config, or discovered with the right stream (after a stereo frame)."""
        return self._stereo

    def _stopped(self) -> bool:
        cfg = self.config
        return bool(self._crash_reason) or (
            cfg.bounds is not None and self._pos is not None and not cfg.bounds.contains(self._pos)
        )

    async def status(self) -> FlightStatus:
        pos = self._pos if self._pos is not None else Ned(math.nan, math.nan, math.nan)
        bounds = self.config.bounds
        out = bounds is not None and self._pos is not None and not bounds.contains(self._pos)
        yaw_deg = math.nan if self._euler_deg is None else self._euler_deg[2]
        return FlightStatus(
            self._now_s(), pos, bool(self._crash_reason), self._crash_reason, out, yaw_deg
        )

    @_vehicle_call
    async def take_off(self, alt_m: float) -> FlightStatus:
        from mavsdk.asyncio.plugins.offboard import VelocityBodyYawspeed
        from mavsdk.asyncio.plugins.telemetry import FlightMode

        alt_m = check_altitude(alt_m, "take_off: the altitude")
        cfg = self.config
        self._crash_reason = ""
        async with asyncio.timeout(cfg.command_timeout_s * 3):
            await self.action.set_takeoff_altitude(alt_m)
            await self.action.arm()
        # From the first armed sample on, the vehicle disarming by itself is a crash (a
        # stale "disarmed" sample right after the arm's ack must not count as one).
        await self._wait_for(lambda: self._armed, cfg.command_timeout_s, "the armed state")
        self._flying = True
        async with asyncio.timeout(cfg.command_timeout_s):
            await self.action.takeoff()
        # PX4 climbs and switches to HOLD at the altitude (the SITL 0.3 m below it); from
        # takeoff_alt_tolerance_m below it and in HOLD, the settle, in that hold; then
        # offboard at zero velocity. The in-process platform flies the same sequence.
        await self._wait_for_sample(
            lambda: (
                self._stopped()
                or (
                    self._pos is not None
                    and settle.reached_altitude(self._pos, alt_m, cfg.step)
                    and self._flight_mode == FlightMode.HOLD
                )
            ),
            self._wall(alt_m / 0.5 + 10.0),
            "the takeoff altitude and HOLD",
        )
        if self._stopped():
            return await self.status()
        await self._hold_until_settled()
        if self._stopped():
            return await self.status()
        async with asyncio.timeout(cfg.command_timeout_s):
            await self.offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
            await self.offboard.start()
        return await self.status()

    @_vehicle_call
    async def act(self, action: Action) -> ActionReport:
        from mavsdk.asyncio.plugins.offboard import VelocityBodyYawspeed

        step, cfg = self.config.step, self.config
        vel_frd_mps = step_velocity_frd(action, step)
        if self._crash_reason:
            raise VehicleCrashedError(f"crashed ({self._crash_reason})")
        # The step's command goes out as its end's does, right on the arrival of a live
        # attitude sample (after any backlog), and is timed from that sample: both then
        # reach the vehicle alike late, and the step lasts duration_s of its clock.
        await self._catch_up()
        async with asyncio.timeout(self._wall(2.0 / settle.SAMPLE_HZ)):
            await self._attitude_sample.wait()
        t0 = self._now_s()
        async with asyncio.timeout(cfg.command_timeout_s):
            await self.offboard.set_velocity_body(VelocityBodyYawspeed(*vel_frd_mps, 0.0))
        await self._wait_for(
            lambda: self._stopped() or self._now_s() >= t0 + step.duration_s,
            self._wall(step.duration_s),
            "the end of the step",
        )
        async with asyncio.timeout(cfg.command_timeout_s):
            await self.offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
        if self._stopped():
            return ActionReport(action, False, self._now_s())
        settled = await self._hold_until_settled()
        return ActionReport(action, settled, self._now_s())

    async def _catch_up(self) -> None:
        """Bring the clock up to the vehicle's time now before a step is timed from it.

        While the frame was fetched and the vision ran (threads that hold the GIL now and
        then), the telemetry queued up undelivered; a step timed from the last sample then
        was short by that backlog (at a speed factor of 10, up to 0.2 s of a 0.5 s step).
        So take the samples until none comes for half a sample period (wall): a backlog
        arrives in a burst, live samples a period apart."""
        quiet_wall_s = 0.5 / settle.SAMPLE_HZ * self._clock.wall_per_vehicle_s()
        with contextlib.suppress(TimeoutError):
            async with asyncio.timeout(self._wall(10.0 / settle.SAMPLE_HZ)):
                while True:
                    try:
                        async with asyncio.timeout(quiet_wall_s):
                            await self._attitude_sample.wait()
                    except TimeoutError:
                        return

    async def _hold_until_settled(self) -> bool:
        """Hold until mission.settle says settled or timed out, on every attitude sample (a
        new stamp of the vehicle's clock, with the latest velocity); the next frame is one
        taken at or after that moment."""
        step = self.config.step
        detector = settle.SettleDetector(step, self._now_s())
        while True:
            async with asyncio.timeout(self._wall(step.settle_timeout_s)):
                await self._attitude_sample.wait()
            if self._stopped():
                return False
            sample = self._motion()
            verdict = detector.update(sample)
            if verdict is not settle.Verdict.HOLDING:
                self._frame_after_s = sample.time_s
                return verdict is settle.Verdict.SETTLED

    @_vehicle_call
    async def frame(self, stereo: bool = False) -> Frames:
        if self._source is None:
            raise NotConnectedError("frame: not connected")
        timeout_s = self._wall(2.0)
        if not stereo:
            image, stamp = await self._source.frame_at_or_after(self._frame_after_s, timeout_s)
            return Frames(image, stamp)
        if self._right_source is None:
            await self.discover_stereo()  # opens it, or raises StereoUnavailableError
        right_source = self._right_source
        if right_source is None:
            raise StereoUnavailableError("the right stream could not be opened")
        # The left frame at or after the settle, then the right one of the same moment.
        after_s = self._frame_after_s
        for _ in range(5):
            left, left_s = await self._source.frame_at_or_after(after_s, timeout_s)
            right, right_s = await right_source.frame_at_or_after(left_s, timeout_s)
            if abs(right_s - left_s) <= self.config.stereo_pair_tolerance_s:
                return Frames(left, left_s, right)
            after_s = right_s
        raise StereoUnavailableError("the stereo streams do not give frames of the same moment")

    @_vehicle_call
    async def fly_forward(self, distance_m: float) -> FlightStatus:
        from mavsdk.asyncio.plugins.offboard import PositionNedYaw, VelocityBodyYawspeed

        distance_m = check_forward_distance(distance_m)
        if self._crash_reason:
            raise VehicleCrashedError(f"crashed ({self._crash_reason})")
        cfg, step = self.config, self.config.step
        if self._pos is None or self._euler_deg is None or self.pos_xy_gain_per_s is None:
            raise NotConnectedError("fly_forward: no telemetry (not connected)")
        yaw_deg = self._euler_deg[2]
        move = ForwardMove.plan(
            self._pos, math.radians(yaw_deg), distance_m, step, self.pos_xy_gain_per_s
        )
        t_end = self._now_s() + move.budget_s
        try:
            async with asyncio.timeout(self._wall(move.budget_s)):
                while self._now_s() < t_end:
                    target, arrived = move.setpoint(self._pos)
                    if arrived and settle.stopped_after_move(self._vel or _AT_REST_NED_MPS, step):
                        break
                    await self.offboard.set_position_ned(PositionNedYaw(*target, yaw_deg))
                    await self._next_sample(self._wall(1.0))
                    if self._stopped():
                        return await self.status()
                else:
                    raise ManoeuvreIncompleteError(f"fly_forward: {distance_m} m not flown in time")
        except TimeoutError as exc:
            raise PlatformTimeout("fly_forward: the vehicle did not answer in time") from exc
        async with asyncio.timeout(cfg.command_timeout_s):
            await self.offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
        return await self.status()

    async def _leave_offboard_and(
        self, command: Callable[[], Awaitable[object]], what: str, vehicle_budget_s: float
    ) -> FlightStatus:
        cfg = self.config
        self._flying = False  # from here on a disarm is the landing's, not a crash
        if self._crash_reason or not self._armed:
            return await self.status()
        async with asyncio.timeout(cfg.command_timeout_s):
            await command()
        await self._wait_for(
            lambda: not self._armed or bool(self._crash_reason), self._wall(vehicle_budget_s), what
        )
        return await self.status()

    @_vehicle_call
    async def land(self) -> FlightStatus:
        """Land here and wait for PX4's auto-disarm."""
        return await self._leave_offboard_and(self.action.land, "landing and disarm", 60.0)

    @_vehicle_call
    async def return_to_launch(self) -> FlightStatus:
        """PX4's RTL (climb to RTL_RETURN_ALT, fly home, land, disarm): back to the start."""
        return await self._leave_offboard_and(self.action.return_to_launch, "RTL and disarm", 120.0)

    @_vehicle_call
    async def return_to_start(
        self, over_alt_m: float, start_ned_m: Ned = _ORIGIN, tolerance_m: float = 0.1
    ) -> FlightStatus:
        """Back to the start point over the scene, then land there and wait for the disarm.

        Offboard position setpoints: climb to ``over_alt_m`` where the vehicle is, fly
        over to above ``start_ned_m``, descend to 1 m and land. (PX4's RTL lands anywhere
        within NAV_ACC_RAD of home, 1 m by default: too coarse for the next episode's
        standoff.) ``over_alt_m`` must clear every obstacle (the default walls are 5 m).
        """
        from mavsdk.asyncio.plugins.offboard import PositionNedYaw

        if not (math.isfinite(over_alt_m) and 1.0 <= over_alt_m <= 100.0):
            raise MissionConfigError(
                f"return_to_start: over_alt_m must be in [1, 100], got {over_alt_m}"
            )
        if self._crash_reason or not self._armed or self._pos is None:
            self._flying = False
            return await self.status()
        yaw_deg = self._euler_deg[2] if self._euler_deg else 0.0
        here = self._pos
        legs = (
            Ned(here.north, here.east, -over_alt_m),
            Ned(start_ned_m.north, start_ned_m.east, -over_alt_m),
            Ned(start_ned_m.north, start_ned_m.east, start_ned_m.down - 1.0),
        )
        for target in legs:
            async with asyncio.timeout(self.config.command_timeout_s):
                await self.offboard.set_position_ned(PositionNedYaw(*target, yaw_deg))
            dist_m = math.dist(tuple(self._pos), tuple(target))

            def arrived(t: Ned = target) -> bool:
                pos = self._pos
                return bool(self._crash_reason) or (
                    pos is not None and math.dist(pos, t) < tolerance_m and self._calm()
                )

            await self._wait_for(
                arrived,
                self._wall(dist_m / 0.5 + 10.0),
                f"the return leg to {tuple(round(v, 2) for v in target)}",
            )
            if self._crash_reason:
                return await self.status()
        return await self.land()
