"""PX4-like arming, flight modes and failsafes on top of the simulator's setpoints.

Runs in the physics thread only (it calls the Simulator): requests come from the
MAVLink side as closures through the physics runner. Times: ``sim_s`` is simulated
time (used for what PX4 measures in its own, lockstepped, time: landing and preflight
disarm); ``wall_s`` is time.monotonic() (used for link-loss timeouts, because clients
time out on the wall clock).
"""

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum, IntEnum
from typing import Protocol

from aircraft.errors import AircraftError
from aircraft.frames import Ned
from aircraft.setpoints import Idle, Land, PositionNed, Setpoint, Takeoff, VelocityNed
from aircraft.sitl.modes import FlightMode
from aircraft.sitl.params import ParamStore
from aircraft.state import VehicleState

log = logging.getLogger(__name__)

# How close counts as "there", for the mode transitions (m).
TAKEOFF_REACHED_TOL_M = 0.3
RTL_ALT_REACHED_TOL_M = 0.5
# Offboard may start if a setpoint came at most this long ago, or COM_OF_LOSS_T if longer (s).
OFFBOARD_FRESH_MIN_S = 0.5
# Entering HOLD faster than this, brake to a stop first, then hold there (m/s).
HOLD_BRAKE_DONE_MPS = 0.3


class MavResult(IntEnum):
    """MAV_RESULT values for COMMAND_ACK."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5


class Severity(IntEnum):
    """MAV_SEVERITY values for STATUSTEXT."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6


class LandedState(IntEnum):
    """MAV_LANDED_STATE values for EXTENDED_SYS_STATE."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class RtlPhase(Enum):
    CLIMB = "climb"
    RETURN = "return"
    LAND = "land"


@dataclass(frozen=True, slots=True)
class StatusEvent:
    severity: Severity
    text: str


@dataclass(frozen=True, slots=True)
class VehicleChanged:
    """Mode or arming changed: send a HEARTBEAT at once."""


Event = StatusEvent | VehicleChanged


class SimControl(Protocol):
    """The part of aircraft.simulator.Simulator the commander drives."""

    def arm(self) -> None: ...
    def disarm(self) -> None: ...
    def set_setpoint(self, sp: Setpoint) -> None: ...
    def crash(self, reason: str) -> None: ...


CollisionChecker = Callable[[Ned, float], str | None]


@dataclass
class _Latches:
    """Failsafes already acted on (reset when the cause goes away or on arming)."""

    battery_low: bool = False
    battery_critical: bool = False
    gcs_lost: bool = False
    offboard_lost_wall_s: float | None = None  # when the offboard-loss HOLD began


@dataclass
class Commander:
    sim: SimControl
    params: ParamStore
    emit: Callable[[Event], None]
    collision_checker: CollisionChecker | None = None

    mode: FlightMode = FlightMode.HOLD
    armed: bool = False
    crashed: bool = False
    landed_state: LandedState = LandedState.ON_GROUND
    state: VehicleState | None = None
    _setpoint: Setpoint | None = None
    _armed_sim_s: float = 0.0
    _taken_off: bool = False
    _ground_since_sim_s: float | None = None
    _takeoff_alt_m: float = 0.0
    _hold_braking: bool = False
    _rtl_phase: RtlPhase = RtlPhase.CLIMB
    _rtl_alt_m: float = 0.0
    _offboard_sp: Setpoint | None = None
    _offboard_sp_wall_s: float = -math.inf
    _last_gcs_heartbeat_wall_s: float | None = None
    _latches: _Latches = field(default_factory=_Latches)

    # ----- helpers -------------------------------------------------------------------

    def _say(self, severity: Severity, text: str) -> None:
        log.info("STATUSTEXT %s: %s", severity.name, text)
        self.emit(StatusEvent(severity, text))

    def _apply(self, sp: Setpoint) -> None:
        if sp == self._setpoint:
            return
        try:
            self.sim.set_setpoint(sp)
        except AircraftError as exc:  # e.g. refused after a crash: keep the commander going
            log.warning("setpoint %r refused: %s", sp, exc)
            return
        self._setpoint = sp

    def _pose(self) -> tuple[Ned, float]:
        if self.state is None:
            return Ned(0.0, 0.0, 0.0), 0.0
        return self.state.pos_ned_m, self.state.euler_rad.yaw

    def _on_ground(self) -> bool:
        return self.state is None or self.state.on_ground

    def _height_m(self) -> float:
        return 0.0 if self.state is None else -self.state.pos_ned_m.down

    def _hold_here(self) -> None:
        """Hold where the vehicle stops: brake first if moving (as PX4's Hold), then hold."""
        self._hold_braking = False
        if self.armed and not self._on_ground():
            pos, yaw = self._pose()
            vel = self.state.vel_ned_mps if self.state is not None else Ned(0.0, 0.0, 0.0)
            if math.hypot(vel.north, vel.east) > HOLD_BRAKE_DONE_MPS:
                self._hold_braking = True
                self._apply(VelocityNed(Ned(0.0, 0.0, 0.0), yaw))
            else:
                self._apply(PositionNed(pos, yaw))
        else:
            self._apply(Idle())

    def _set_mode(self, mode: FlightMode, reason: str | None = None) -> None:
        if mode == self.mode:
            return
        previous, self.mode = self.mode, mode
        if reason:
            self._say(Severity.WARNING, f"{reason}: {mode.name}")
        else:
            self._say(Severity.INFO, f"Mode {previous.name} -> {mode.name}")
        if mode != FlightMode.HOLD:
            self._latches.offboard_lost_wall_s = None
        self.emit(VehicleChanged())

    def _offboard_fresh(self, wall_s: float) -> bool:
        window_s = max(OFFBOARD_FRESH_MIN_S, self.params.get_float("COM_OF_LOSS_T"))
        return self._offboard_sp is not None and wall_s - self._offboard_sp_wall_s <= window_s

    # ----- mode entries (also used by failsafes) --------------------------------------

    def _enter_hold(self, reason: str | None = None) -> None:
        self._set_mode(FlightMode.HOLD, reason)
        self._hold_here()

    def _enter_land(self, reason: str | None = None) -> None:
        self._set_mode(FlightMode.LAND, reason)
        if self.armed and not self._on_ground():
            self._apply(Land())

    def _enter_rtl(self, reason: str | None = None) -> None:
        self._set_mode(FlightMode.RTL, reason)
        pos, yaw = self._pose()
        self._rtl_alt_m = max(self._height_m(), self.params.get_float("RTL_RETURN_ALT"))
        horizontal_m = math.hypot(pos.north, pos.east)
        if horizontal_m <= self.params.get_float("RTL_MIN_DIST"):
            self._rtl_phase = RtlPhase.LAND
            self._apply(Land())
        else:
            self._rtl_phase = RtlPhase.CLIMB
            self._apply(PositionNed(Ned(pos.north, pos.east, -self._rtl_alt_m), yaw))

    # ----- requests from MAVLink (each idempotent) ------------------------------------

    def request_arm(self, force: bool = False) -> MavResult:
        if self.armed:
            return MavResult.ACCEPTED
        if self.crashed:
            self._say(Severity.CRITICAL, "Arming denied: vehicle crashed")
            return MavResult.DENIED
        if not force:
            if not self._on_ground():
                self._say(Severity.CRITICAL, "Arming denied: not landed")
                return MavResult.DENIED
            if self.mode in (FlightMode.MISSION, FlightMode.RTL, FlightMode.LAND):
                self._say(Severity.CRITICAL, f"Arming denied: not in {self.mode.name}")
                return MavResult.DENIED
            if self.mode == FlightMode.OFFBOARD and self._offboard_sp is None:
                self._say(Severity.CRITICAL, "Arming denied: no offboard setpoint")
                return MavResult.DENIED
            battery = None if self.state is None else self.state.battery.remaining_frac
            if battery is not None and battery <= self.params.get_float("BAT_CRIT_THR"):
                self._say(Severity.CRITICAL, "Arming denied: battery critical")
                return MavResult.DENIED
        try:
            self.sim.arm()
        except AircraftError as exc:
            self._say(Severity.CRITICAL, f"Arming failed: {exc}")
            return MavResult.FAILED
        self.armed = True
        self._armed_sim_s = 0.0 if self.state is None else self.state.time_s
        self._taken_off = False
        self._ground_since_sim_s = None
        self._latches = _Latches()
        self._setpoint = None
        if self.mode == FlightMode.OFFBOARD and self._offboard_sp is not None:
            self._apply(self._offboard_sp)
        else:
            self._apply(Idle())
        self._say(Severity.INFO, "Armed by external command")
        self.emit(VehicleChanged())
        return MavResult.ACCEPTED

    def request_disarm(self, force: bool = False, reason: str = "external command") -> MavResult:
        if not self.armed:
            return MavResult.ACCEPTED
        if not force and not self._on_ground():
            self._say(Severity.CRITICAL, "Disarming denied: not landed")
            return MavResult.DENIED
        return self._disarm(reason)

    def _disarm(self, reason: str) -> MavResult:
        try:
            self.sim.disarm()
        except AircraftError as exc:
            self._say(Severity.CRITICAL, f"Disarming failed: {exc}")
            return MavResult.FAILED
        self.armed = False
        self._setpoint = None
        self._say(Severity.INFO, f"Disarmed by {reason}")
        # Like PX4 after landing, leave the auto modes so the next arm() is accepted.
        if self.mode in (FlightMode.TAKEOFF, FlightMode.LAND, FlightMode.RTL):
            self._set_mode(FlightMode.HOLD)
        self.emit(VehicleChanged())
        return MavResult.ACCEPTED

    def request_takeoff(self, alt_m: float | None = None) -> MavResult:
        """Take off to ``alt_m`` above home (None: MIS_TAKEOFF_ALT).

        As PX4's navigator: a request below MIS_TAKEOFF_ALT is raised to it ("Using
        minimum takeoff altitude"), and a vehicle already higher does not descend.
        """
        if not self.armed:
            self._say(Severity.CRITICAL, "Takeoff denied: disarmed")
            return MavResult.DENIED
        min_alt_m = self.params.get_float("MIS_TAKEOFF_ALT")
        if alt_m is not None and not (math.isfinite(alt_m) and alt_m <= 500.0):
            self._say(Severity.CRITICAL, f"Takeoff denied: altitude {alt_m} m")
            return MavResult.DENIED
        if alt_m is None:
            target_m = min_alt_m
            if self.mode != FlightMode.TAKEOFF:
                self._say(Severity.INFO, f"Using minimum takeoff altitude: {min_alt_m:.2f} m")
        elif alt_m < min_alt_m:
            target_m = min_alt_m
            if alt_m < min_alt_m - 0.1 and self.mode != FlightMode.TAKEOFF:
                self._say(Severity.CRITICAL, f"Using minimum takeoff altitude: {min_alt_m:.2f} m")
        else:
            target_m = alt_m
        if not self._on_ground() and self._height_m() > target_m:
            target_m = self._height_m()
            self._say(Severity.CRITICAL, "Already higher than takeoff altitude")
        if self.mode == FlightMode.TAKEOFF and abs(target_m - self._takeoff_alt_m) < 1e-6:
            return MavResult.ACCEPTED
        self._takeoff_alt_m = target_m
        self._set_mode(FlightMode.TAKEOFF)
        if self._on_ground():
            self._apply(Takeoff(target_m))
        else:
            pos, yaw = self._pose()
            self._apply(PositionNed(Ned(pos.north, pos.east, -target_m), yaw))
        return MavResult.ACCEPTED

    def request_land(self) -> MavResult:
        if not self.armed or self._on_ground():
            self._say(Severity.WARNING, "Land denied: already landed")
            return MavResult.DENIED
        self._enter_land()
        return MavResult.ACCEPTED

    def request_rtl(self) -> MavResult:
        if not self.armed or self._on_ground():
            self._say(Severity.WARNING, "Return denied: landed")
            return MavResult.DENIED
        if self.mode != FlightMode.RTL:
            self._enter_rtl()
        return MavResult.ACCEPTED

    def request_hold(self) -> MavResult:
        if self.mode != FlightMode.HOLD:
            self._enter_hold()
        return MavResult.ACCEPTED

    def request_mode(self, mode: FlightMode, wall_s: float) -> MavResult:
        if mode == self.mode:
            return MavResult.ACCEPTED
        if mode in (FlightMode.HOLD, FlightMode.POSCTL):
            self._set_mode(mode)
            self._hold_here()
            return MavResult.ACCEPTED
        if mode == FlightMode.OFFBOARD:
            if not self._offboard_fresh(wall_s):
                self._say(Severity.CRITICAL, "Offboard denied: no recent setpoint")
                return MavResult.DENIED
            self._set_mode(FlightMode.OFFBOARD)
            if self.armed and self._offboard_sp is not None:
                self._apply(self._offboard_sp)
            return MavResult.ACCEPTED
        if mode == FlightMode.TAKEOFF:
            return self.request_takeoff()
        if mode == FlightMode.LAND:
            return self.request_land()
        if mode == FlightMode.RTL:
            return self.request_rtl()
        self._say(Severity.CRITICAL, f"Mode {mode.name} not available")
        return MavResult.DENIED

    def request_reposition(self, pos_ned_m: Ned, yaw_rad: float | None) -> MavResult:
        """DO_REPOSITION: fly to a point and hold there (PX4 switches to HOLD)."""
        if not self.armed or self._on_ground():
            self._say(Severity.WARNING, "Reposition denied: not flying")
            return MavResult.DENIED
        _, yaw_now = self._pose()
        self._set_mode(FlightMode.HOLD)
        self._hold_braking = False
        self._apply(PositionNed(pos_ned_m, yaw_now if yaw_rad is None else yaw_rad))
        return MavResult.ACCEPTED

    def offer_offboard_setpoint(self, sp: Setpoint, wall_s: float) -> None:
        self._offboard_sp = sp
        self._offboard_sp_wall_s = wall_s
        if self.mode == FlightMode.OFFBOARD and self.armed:
            self._apply(sp)

    def note_gcs_heartbeat(self, wall_s: float) -> None:
        self._last_gcs_heartbeat_wall_s = wall_s

    # ----- the periodic update ----------------------------------------------------------

    def tick(self, state: VehicleState, wall_s: float) -> None:
        """After each physics chunk: landing/crash detection, mode progress, failsafes."""
        self.state = state
        if state.armed != self.armed and self.armed:
            # The simulator disarmed by itself (e.g. after a crash).
            self.armed = False
            self._setpoint = None
            self.emit(VehicleChanged())
        self._check_crash(state)
        if self.armed:
            if not state.on_ground:
                self._taken_off = True
            self._check_ground(state)
        if self.armed:
            self._progress_mode(state)
            self._check_failsafes(state, wall_s)
        self.landed_state = self._landed_state(state)

    def _check_crash(self, state: VehicleState) -> None:
        if self.crashed:
            return
        reason = None
        roll_deg = abs(math.degrees(state.euler_rad.roll))
        pitch_deg = abs(math.degrees(state.euler_rad.pitch))
        if state.crashed:
            reason = "impact"
        elif roll_deg > self.params.get_float("FD_FAIL_R") or pitch_deg > self.params.get_float(
            "FD_FAIL_P"
        ):
            reason = f"attitude failure (roll {roll_deg:.0f}, pitch {pitch_deg:.0f} deg)"
        elif self.collision_checker is not None and self.armed and not state.on_ground:
            try:
                reason = self.collision_checker(state.pos_ned_m, state.euler_rad.yaw)
            except Exception:  # a broken checker must not stop the physics thread
                log.exception("collision checker failed")
                reason = None
            if reason:
                reason = f"collision: {reason}"
        if reason is None:
            return
        self.crashed = True
        if not state.crashed:
            try:
                self.sim.crash(reason)
            except AircraftError:
                log.exception("sim.crash failed")
        self._say(Severity.EMERGENCY, f"Crash detected: {reason}")
        if self.armed:
            self._disarm("crash detection")

    def _check_ground(self, state: VehicleState) -> None:
        if state.on_ground and self._taken_off:
            if self._ground_since_sim_s is None:
                self._ground_since_sim_s = state.time_s
                self._say(Severity.INFO, "Landing detected")
            delay_s = self.params.get_float("COM_DISARM_LAND")
            if delay_s >= 0 and state.time_s - self._ground_since_sim_s >= delay_s:
                self._disarm("auto disarm on land")
            return
        if not state.on_ground:
            self._ground_since_sim_s = None
            return
        delay_s = self.params.get_float("COM_DISARM_PRFLT")
        if not self._taken_off and delay_s >= 0 and state.time_s - self._armed_sim_s >= delay_s:
            self._disarm(f"auto disarm: no takeoff within {delay_s:g} s")

    def _progress_mode(self, state: VehicleState) -> None:
        pos, yaw = state.pos_ned_m, state.euler_rad.yaw
        height_m = -pos.down
        if self._hold_braking:
            if self.mode not in (FlightMode.HOLD, FlightMode.POSCTL):
                self._hold_braking = False
            elif math.hypot(state.vel_ned_mps.north, state.vel_ned_mps.east) <= HOLD_BRAKE_DONE_MPS:
                self._hold_braking = False
                self._apply(PositionNed(pos, yaw))
        if self.mode == FlightMode.TAKEOFF:
            if height_m >= self._takeoff_alt_m - TAKEOFF_REACHED_TOL_M:
                self._set_mode(FlightMode.HOLD)
                self._apply(PositionNed(Ned(pos.north, pos.east, -self._takeoff_alt_m), yaw))
        elif self.mode == FlightMode.RTL:
            if self._rtl_phase == RtlPhase.CLIMB:
                if height_m >= self._rtl_alt_m - RTL_ALT_REACHED_TOL_M:
                    self._rtl_phase = RtlPhase.RETURN
                    self._say(Severity.INFO, "RTL: returning home")
                    bearing_rad = math.atan2(-pos.east, -pos.north)
                    self._apply(PositionNed(Ned(0.0, 0.0, -self._rtl_alt_m), bearing_rad))
            elif self._rtl_phase == RtlPhase.RETURN and math.hypot(
                pos.north, pos.east
            ) <= self.params.get_float("NAV_ACC_RAD"):
                self._rtl_phase = RtlPhase.LAND
                self._say(Severity.INFO, "RTL: landing at home")
                self._apply(Land())

    def _check_failsafes(self, state: VehicleState, wall_s: float) -> None:
        flying = not state.on_ground
        latches = self._latches
        # Offboard setpoint loss -> HOLD, then LAND if nobody takes over.
        if self.mode == FlightMode.OFFBOARD:
            lost_after_s = self.params.get_float("COM_OF_LOSS_T")
            if wall_s - self._offboard_sp_wall_s > lost_after_s:
                self._enter_hold("Failsafe: offboard setpoints lost")
                latches.offboard_lost_wall_s = wall_s
        elif (
            self.mode == FlightMode.HOLD
            and latches.offboard_lost_wall_s is not None
            and wall_s - latches.offboard_lost_wall_s > self.params.get_float("SIM_OBL_LAND_T")
        ):
            latches.offboard_lost_wall_s = None
            if flying:
                self._enter_land("Failsafe: no offboard control")
        # Ground-station link loss.
        last_hb_s = self._last_gcs_heartbeat_wall_s
        if last_hb_s is not None:
            lost = wall_s - last_hb_s > self.params.get("COM_DL_LOSS_T")
            if lost and not latches.gcs_lost:
                latches.gcs_lost = True
                self._act_on_link_loss(flying)
            elif not lost and latches.gcs_lost:
                latches.gcs_lost = False
                self._say(Severity.INFO, "Data link regained")
        # Battery.
        remaining = state.battery.remaining_frac
        if self.params.get("COM_LOW_BAT_ACT") == 0:
            if remaining <= self.params.get_float("BAT_LOW_THR") and not latches.battery_low:
                latches.battery_low = True
                self._say(Severity.WARNING, f"Low battery: {remaining:.0%}")
            return
        if remaining <= self.params.get_float("BAT_CRIT_THR") and not latches.battery_critical:
            latches.battery_critical = latches.battery_low = True
            if flying and self.mode != FlightMode.LAND:
                self._enter_land(f"Failsafe: battery critical ({remaining:.0%})")
            else:
                self._say(Severity.CRITICAL, f"Battery critical: {remaining:.0%}")
        elif remaining <= self.params.get_float("BAT_LOW_THR") and not latches.battery_low:
            latches.battery_low = True
            if flying and self.mode not in (FlightMode.RTL, FlightMode.LAND):
                self._enter_rtl(f"Failsafe: battery low ({remaining:.0%})")
            else:
                self._say(Severity.WARNING, f"Low battery: {remaining:.0%}")

    def _act_on_link_loss(self, flying: bool) -> None:
        action = self.params.get("NAV_DLL_ACT")
        if not flying or action == 0 or self.mode in (FlightMode.LAND, FlightMode.RTL):
            self._say(Severity.WARNING, "Data link lost")
            return
        if action == 1:
            self._enter_hold("Failsafe: data link lost")
        elif action == 2:
            self._enter_rtl("Failsafe: data link lost")
        else:
            self._enter_land("Failsafe: data link lost")

    def _landed_state(self, state: VehicleState) -> LandedState:
        if not self.armed or state.on_ground:
            return LandedState.ON_GROUND
        if self.mode == FlightMode.TAKEOFF:
            return LandedState.TAKEOFF
        if self.mode == FlightMode.LAND or (
            self.mode == FlightMode.RTL and self._rtl_phase == RtlPhase.LAND
        ):
            return LandedState.LANDING
        return LandedState.IN_AIR
