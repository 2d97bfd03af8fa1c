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
from enum import Enum

from aircraft.errors import AircraftError
from aircraft.frames import Ned
from aircraft.setpoints import Idle, Land, PositionNed, Setpoint, Takeoff, VelocityNed
from aircraft.sitl.commander_types import (
    CollisionChecker,
    Event,
    LandedState,
    MavResult,
    Severity,
    SimControl,
    StatusEvent,
    VehicleChanged,
)
from aircraft.sitl.failsafes import Latches, check_crash, check_failsafes, check_ground
from aircraft.sitl.modes import Px4Mode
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


class RtlPhase(Enum):
    CLIMB = "climb"
    RETURN = "return"
    LAND = "land"


@dataclass
class Commander:
    sim: SimControl
    params: ParamStore
    emit: Callable[[Event], None]
    collision_checker: CollisionChecker | None = None

    mode: Px4Mode = Px4Mode.HOLD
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
    _latches: Latches = field(default_factory=Latches)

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

    def _set_mode(self, mode: Px4Mode, reason: str | None = None) -> None:
        if mode == self.mode:
            return
        previous, self.mode = self.mode, mode
        if reason:
            self._say(Severity.WARNING, f"{reason}: {mode.name}")
        else:
            self._say(Severity.INFO, f"Mode {previous.name} -> {mode.name}")
        if mode != Px4Mode.HOLD:
            self._latches.offboard_lost_wall_s = None
        self.emit(VehicleChanged())

    def _offboard_fresh(self, wall_s: float) -> bool:
        window_s = max(OFFBOARD_FRESH_MIN_S, self.params.get_float("COM_OF_LOSS_T"))
        return self._offboard_sp is not None and wall_s - self._offboard_sp_wall_s <= window_s

    # ----- mode entries (also used by failsafes) --------------------------------------

    def _enter_hold(self, reason: str | None = None) -> None:
        self._set_mode(Px4Mode.HOLD, reason)
        self._hold_here()

    def _enter_land(self, reason: str | None = None) -> None:
        self._set_mode(Px4Mode.LAND, reason)
        if self.armed and not self._on_ground():
            self._apply(Land())

    def _enter_rtl(self, reason: str | None = None) -> None:
        self._set_mode(Px4Mode.RTL, reason)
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
            if self.mode in (Px4Mode.MISSION, Px4Mode.RTL, Px4Mode.LAND):
                self._say(Severity.CRITICAL, f"Arming denied: not in {self.mode.name}")
                return MavResult.DENIED
            if self.mode == Px4Mode.OFFBOARD and self._offboard_sp is None:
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
        self._latches = Latches()
        self._setpoint = None
        if self.mode == Px4Mode.OFFBOARD and self._offboard_sp is not None:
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
        if self.mode in (Px4Mode.TAKEOFF, Px4Mode.LAND, Px4Mode.RTL):
            self._set_mode(Px4Mode.HOLD)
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
            if self.mode != Px4Mode.TAKEOFF:
                self._say(Severity.INFO, f"Using minimum takeoff altitude: {min_alt_m:.2f} m")
        elif alt_m < min_alt_m:
            target_m = min_alt_m
            if alt_m < min_alt_m - 0.1 and self.mode != Px4Mode.TAKEOFF:
                self._say(Severity.CRITICAL, f"Using minimum takeoff altitude: {min_alt_m:.2f} m")
        else:
            target_m = alt_m
        if not self._on_ground() and self._height_m() > target_m:
            target_m = self._height_m()
            self._say(Severity.CRITICAL, "Already higher than takeoff altitude")
        if self.mode == Px4Mode.TAKEOFF and abs(target_m - self._takeoff_alt_m) < 1e-6:
            return MavResult.ACCEPTED
        self._takeoff_alt_m = target_m
        self._set_mode(Px4Mode.TAKEOFF)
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
        if self.mode != Px4Mode.RTL:
            self._enter_rtl()
        return MavResult.ACCEPTED

    def request_hold(self) -> MavResult:
        if self.mode != Px4Mode.HOLD:
            self._enter_hold()
        return MavResult.ACCEPTED

    def request_mode(self, mode: Px4Mode, wall_s: float) -> MavResult:
        if mode == self.mode:
            return MavResult.ACCEPTED
        if mode in (Px4Mode.HOLD, Px4Mode.POSCTL):
            self._set_mode(mode)
            self._hold_here()
            return MavResult.ACCEPTED
        if mode == Px4Mode.OFFBOARD:
            if not self._offboard_fresh(wall_s):
                self._say(Severity.CRITICAL, "Offboard denied: no recent setpoint")
                return MavResult.DENIED
            self._set_mode(Px4Mode.OFFBOARD)
            if self.armed and self._offboard_sp is not None:
                self._apply(self._offboard_sp)
            return MavResult.ACCEPTED
        if mode == Px4Mode.TAKEOFF:
            return self.request_takeoff()
        if mode == Px4Mode.LAND:
            return self.request_land()
        if mode == Px4Mode.RTL:
            return self.request_rtl()
        self._say(Severity.CRITICAL, f"Mode {mode.name} not available")
        return MavResult.DENIED

    def request_reposition(self, pos_ned_m: Ned, yaw_rad: float | None) -> MavResult:
        """DO_REPOSITION: fly to a point and hold there (PX4 switches to HOLD)."""
        if not self.armed or self._on_ground():
            self._say(Severity.WARNING, "Reposition denied: not flying")
            return MavResult.DENIED
        _, yaw_now = self._pose()
        self._set_mode(Px4Mode.HOLD)
        self._hold_braking = False
        self._apply(PositionNed(pos_ned_m, yaw_now if yaw_rad is None else yaw_rad))
        return MavResult.ACCEPTED

    def offer_offboard_setpoint(self, sp: Setpoint, wall_s: float) -> None:
        self._offboard_sp = sp
        self._offboard_sp_wall_s = wall_s
        if self.mode == Px4Mode.OFFBOARD and self.armed:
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
        check_crash(self, state)
        if self.armed:
            if not state.on_ground:
                self._taken_off = True
            check_ground(self, state)
        if self.armed:
            self._progress_mode(state)
            check_failsafes(self, state, wall_s)
        self.landed_state = self._landed_state(state)

    def _progress_mode(self, state: VehicleState) -> None:
        pos, yaw = state.pos_ned_m, state.euler_rad.yaw
        height_m = -pos.down
        if self._hold_braking:
            if self.mode not in (Px4Mode.HOLD, Px4Mode.POSCTL):
                self._hold_braking = False
            elif math.hypot(state.vel_ned_mps.north, state.vel_ned_mps.east) <= HOLD_BRAKE_DONE_MPS:
                self._hold_braking = False
                self._apply(PositionNed(pos, yaw))
        if self.mode == Px4Mode.TAKEOFF:
            if height_m >= self._takeoff_alt_m - TAKEOFF_REACHED_TOL_M:
                self._set_mode(Px4Mode.HOLD)
                self._apply(PositionNed(Ned(pos.north, pos.east, -self._takeoff_alt_m), yaw))
        elif self.mode == Px4Mode.RTL:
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

    def _landed_state(self, state: VehicleState) -> LandedState:
        if not self.armed or state.on_ground:
            return LandedState.ON_GROUND
        if self.mode == Px4Mode.TAKEOFF:
            return LandedState.TAKEOFF
        if self.mode == Px4Mode.LAND or (
            self.mode == Px4Mode.RTL and self._rtl_phase == RtlPhase.LAND
        ):
            return LandedState.LANDING
        return LandedState.IN_AIR
