"""The in-process platform: the lockstep Simulator and a sim_camera renderer, in simulated time.

No wall-clock waits anywhere: every method advances the simulator by exactly the
simulated time the manoeuvre takes and returns. This is the fast experiment path
(thousands of episodes); ``scripts/bench_mission.py`` measures it.

The methods are coroutines so that the episode loop is the same code as over MAVSDK,
but they compute inline (they never await anything slow): an in-process run is the
only work of its event loop. The simulator is not thread-safe and is only touched
from the caller's thread.

Collisions: ``Scene.first_collision`` of the vehicle's box at every check period
(``check_period_s`` of simulated time) once it is airborne; the floor counts from the
end of the takeoff on (touching any scene surface is a crash, spec: tasks.md). The
simulator's own crash (impact, divergence) and a tilt beyond ``crash_tilt_deg`` count
too. Out of the scene's bounds is ``out_of_bounds`` (the episode is lost).
"""

import math
from dataclasses import dataclass, field

from aircraft.frames import Frd
from aircraft.setpoints import Land, PositionNed, Takeoff, VelocityBody
from aircraft.simulator import SimConfig, Simulator, Wind
from aircraft.state import VehicleState
from mission import settle
from mission.errors import ManoeuvreIncompleteError, MissionConfigError, VehicleCrashedError
from mission.manoeuvres import (
    DEFAULT_STEP,
    ForwardMove,
    StepConfig,
    check_altitude,
    step_velocity_frd,
)
from mission.platform import ActionReport, FlightStatus, Frames
from mission.vision.config import StereoCalibration
from pfcbg.actions import Action
from sim_camera.camera import PinholeCamera, StereoRig
from sim_camera.render import Renderer, SensorEffects
from sim_camera.scene import Scene

_HOLD = VelocityBody(Frd(0.0, 0.0, 0.0), 0.0)


@dataclass(frozen=True)
class InProcessConfig:
    """Simulator, camera and check settings of the in-process platform.

    ``physics_hz`` 250 is the simulator's lowest allowed rate (docs/aircraft.md): the
    fastest; the decisions do not depend on it (the steps are slow manoeuvres).
    """

    sim: SimConfig = field(default_factory=lambda: SimConfig(physics_hz=250.0, ctrl_hz=50.0))
    camera: PinholeCamera = field(default_factory=PinholeCamera)  # spec: 640x480, 60 deg
    stereo_baseline_m: float = 0.15
    step: StepConfig = DEFAULT_STEP
    check_period_s: float = 0.02  # collision and bounds checks during a step (simulated time)
    # ... and during holds, the takeoff, the forward move and the landing, where the
    # checks cost more than the physics they watch (a state and a collision test each)
    hold_check_period_s: float = 0.04
    takeoff_timeout_s: float = 20.0
    land_timeout_s: float = 20.0
    crash_tilt_deg: float = 60.0  # PX4's FD_FAIL_R / FD_FAIL_P
    effects: SensorEffects | None = None  # camera noise / blur, None for clean frames

    def __post_init__(self) -> None:
        if not isinstance(self.sim, SimConfig):
            raise MissionConfigError("InProcessConfig.sim must be an aircraft SimConfig")
        if not isinstance(self.camera, PinholeCamera):
            raise MissionConfigError("InProcessConfig.camera must be a sim_camera PinholeCamera")
        if not isinstance(self.step, StepConfig):
            raise MissionConfigError("InProcessConfig.step must be a StepConfig")
        for name in (
            "stereo_baseline_m",
            "check_period_s",
            "hold_check_period_s",
            "takeoff_timeout_s",
            "land_timeout_s",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
                raise MissionConfigError(f"InProcessConfig.{name} must be positive, got {v!r}")
        if not 0.0 < self.crash_tilt_deg < 90.0:
            raise MissionConfigError("InProcessConfig.crash_tilt_deg must be in (0, 90)")
        for name in ("check_period_s", "hold_check_period_s"):
            period_steps = getattr(self, name) * self.sim.physics_hz
            if abs(period_steps - round(period_steps)) > 1e-6:
                raise MissionConfigError(f"{name} must be a whole number of physics steps")
        if self.hold_check_period_s > 0.1:
            raise MissionConfigError("hold_check_period_s above 0.1 s misses collisions")


def _motion(s: VehicleState) -> settle.MotionSample:
    """The settle detector's sample: the body roll and pitch rates (p, q) in deg/s."""
    r = s.rate_frd_radps
    return settle.MotionSample(
        s.time_s, s.vel_ned_mps, math.degrees(r.forward), math.degrees(r.right)
    )


class InProcessPlatform:
    """A ``mission.platform.Platform`` over the in-process simulator and a rendered scene.

    ``reset(scene, seed)`` puts the vehicle back on the ground at the origin for a new
    episode (a fresh JSBSim instance: same seed, same decisions, same trajectory).
    """

    in_simulated_time = True

    def __init__(
        self,
        scene: Scene,
        config: InProcessConfig | None = None,
        seed: int = 0,
        wind: Wind | None = None,
    ) -> None:
        self.config = InProcessConfig() if config is None else config
        if not isinstance(self.config, InProcessConfig):
            raise MissionConfigError("InProcessPlatform needs an InProcessConfig")
        self._sim = Simulator(self.config.sim)
        self._rig = StereoRig(self.config.camera, self.config.stereo_baseline_m)
        self._calibration = StereoCalibration(self._rig.fx_px, self._rig.baseline_m)
        self._period_s = self.config.check_period_s
        self._hold_period_s = self.config.hold_check_period_s
        self._tilt_max_rad = math.radians(self.config.crash_tilt_deg)
        self._scene: Scene | None = None
        self._renderer: Renderer | None = None
        self.reset(scene, seed, wind)

    # ---- episode lifecycle ---------------------------------------------------------
    def reset(self, scene: Scene | None = None, seed: int = 0, wind: Wind | None = None) -> None:
        """On the ground at the origin, disarmed; ``scene`` None keeps the current one."""
        if scene is not None:
            if not isinstance(scene, Scene):
                raise MissionConfigError("InProcessPlatform needs a sim_camera Scene")
            if scene is not self._scene:
                self._scene = scene
                self._renderer = Renderer(scene, self.config.camera)
        self._state = self._sim.reset(seed=seed, wind=wind)
        self._crash_reason = ""
        self._floor_counts = False  # from the end of the takeoff on
        self._out_of_bounds = False

    def close(self) -> None:
        self._sim.close()

    @property
    def scene(self) -> Scene:
        assert self._scene is not None  # set in __init__
        return self._scene

    @property
    def simulator(self) -> Simulator:
        return self._sim

    @property
    def stereo_calibration(self) -> StereoCalibration:
        return self._calibration

    # ---- the Platform protocol ------------------------------------------------------
    async def take_off(self, alt_m: float) -> FlightStatus:
        alt_m = check_altitude(alt_m, "take_off: the altitude")
        self._require_flyable()
        sim = self._sim
        sim.arm()
        sim.set_setpoint(Takeoff(alt_m=alt_m))
        t_end = sim.time_s + self.config.takeoff_timeout_s
        while not settle.reached_altitude(self._state.pos_ned_m, alt_m, self.config.step):
            if sim.time_s >= t_end:
                raise ManoeuvreIncompleteError(
                    f"take_off: not at {alt_m} m after {self.config.takeoff_timeout_s} s"
                )
            self._advance(self._hold_period_s)
            if self._stopped():
                return self._status()
        self._hold_until_settled()  # still on the Takeoff setpoint: it holds the altitude
        if not self._stopped():
            sim.set_setpoint(_HOLD)
            self._floor_counts = True
        return self._status()

    async def act(self, action: Action) -> ActionReport:
        step, sim = self.config.step, self._sim
        vel_frd_mps = step_velocity_frd(action, step)
        self._require_flyable()
        sim.set_setpoint(VelocityBody(vel_frd_mps, 0.0))
        t_step_end = sim.time_s + step.duration_s - 1e-9
        while sim.time_s < t_step_end:
            self._advance(self._period_s)
            if self._stopped():
                return ActionReport(action, False, sim.time_s)
        sim.set_setpoint(_HOLD)
        settled = self._hold_until_settled()
        return ActionReport(action, settled, sim.time_s)

    async def frame(self, stereo: bool = False) -> Frames:
        s, renderer = self._state, self._renderer
        assert renderer is not None
        effects = self.config.effects
        if stereo:
            pair = renderer.render_stereo(
                self._rig,
                s.pos_ned_m,
                s.euler_rad,
                effects,
                ground_truth=False,
                sim_time_s=s.time_s,
            )
            return Frames(pair.left.image_bgr, s.time_s, pair.right.image_bgr)
        f = renderer.render(
            s.pos_ned_m, s.euler_rad, effects, ground_truth=False, sim_time_s=s.time_s
        )
        return Frames(f.image_bgr, s.time_s)

    async def fly_forward(self, distance_m: float) -> FlightStatus:
        sim, step, s = self._sim, self.config.step, self._state
        gain = sim.controller_config.pos_xy_p_per_s
        move = ForwardMove.plan(s.pos_ned_m, s.euler_rad.yaw, distance_m, step, gain)
        self._require_flyable()
        t_end = sim.time_s + move.budget_s
        while sim.time_s < t_end:
            target, arrived = move.setpoint(s.pos_ned_m)
            sim.set_setpoint(PositionNed(target, move.yaw_rad))
            s = self._advance(self._hold_period_s)
            if self._stopped():
                return self._status()
            if arrived and settle.stopped_after_move(s.vel_ned_mps, step):
                sim.set_setpoint(_HOLD)
                return self._status()
        raise ManoeuvreIncompleteError(f"fly_forward: {move.distance_m} m not flown in time")

    async def land(self) -> FlightStatus:
        sim = self._sim
        if self._crash_reason or not self._state.armed or self._state.on_ground:
            return self._status()
        self._floor_counts = False
        sim.set_setpoint(Land())
        t_end = sim.time_s + self.config.land_timeout_s
        while sim.time_s < t_end:
            s = self._advance(self._hold_period_s)
            if (s.on_ground and abs(s.vel_ned_mps.down) < 0.05) or self._crash_reason:
                sim.disarm()
                return self._status()
        raise ManoeuvreIncompleteError("land: not on the ground in time")

    async def status(self) -> FlightStatus:
        return self._status()

    # ---- internals ------------------------------------------------------------------
    def _require_flyable(self) -> None:
        if self._crash_reason:
            raise VehicleCrashedError(f"crashed ({self._crash_reason})")

    def _stopped(self) -> bool:
        return bool(self._crash_reason) or self._out_of_bounds

    def _status(self) -> FlightStatus:
        s = self._state
        return FlightStatus(
            s.time_s,
            s.pos_ned_m,
            bool(self._crash_reason),
            self._crash_reason,
            self._out_of_bounds,
            math.degrees(s.euler_rad.yaw),
        )

    def _hold_until_settled(self) -> bool:
        """Hold (on the current setpoint) until mission.settle says settled or timed out."""
        detector = settle.SettleDetector(self.config.step, self._sim.time_s)
        while True:
            s = self._advance(self._hold_period_s)
            if self._stopped():
                return False
            verdict = detector.update(_motion(s))
            if verdict is not settle.Verdict.HOLDING:
                return verdict is settle.Verdict.SETTLED

    def _advance(self, duration_s: float) -> VehicleState:
        """Step the physics, then check crash, tilt, collisions and bounds once."""
        s = self._sim.step(duration_s)
        self._state = s
        if self._crash_reason:
            return s
        scene = self.scene
        pos = s.pos_ned_m
        if s.crashed:
            self._crash_reason = self._sim.crash_reason or "impact"
        elif (
            abs(s.euler_rad.roll) > self._tilt_max_rad
            or abs(s.euler_rad.pitch) > self._tilt_max_rad
        ):
            self._crash_reason = "tilt"
            self._sim.crash("tilt beyond the limit")
        else:
            hit = scene.first_collision(pos, s.euler_rad.yaw, include_floor=self._floor_counts)
            if hit is not None:
                self._crash_reason = hit
                self._sim.crash(f"collision with {hit}")
        if not self._crash_reason and not scene.bounds.contains(pos):
            self._out_of_bounds = True
        if self._crash_reason:
            self._state = self._sim.state
        return s
