"""Crash and landing detection and the failsafes (offboard loss, data link loss, battery).

Plain functions over the commander, run from Commander.tick in the physics thread;
they act through the commander's own mode entries and disarm. Times as in
aircraft.sitl.commander: ``state.time_s`` simulated, ``wall_s`` time.monotonic().
"""

import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from aircraft.errors import AircraftError
from aircraft.sitl.commander_types import Severity
from aircraft.sitl.modes import Px4Mode
from aircraft.state import VehicleState

if TYPE_CHECKING:
    from aircraft.sitl.commander import Commander

# The commander's logger: these messages were the commander's before the split.
log = logging.getLogger("aircraft.sitl.commander")


@dataclass
class Latches:
    """Failsafes already acted on (reset when the cause goes away or on arming)."""

    battery_low: bool = False
    battery_critical: bool = False
    gcs_lost: bool = False
    offboard_lost_wall_s: float | None = None  # when the offboard-loss HOLD began


def check_crash(cmd: "Commander", state: VehicleState) -> None:
    if cmd.crashed:
        return
    reason = None
    roll_deg = abs(math.degrees(state.euler_rad.roll))
    pitch_deg = abs(math.degrees(state.euler_rad.pitch))
    if state.crashed:
        reason = "impact"
    elif roll_deg > cmd.params.get_float("FD_FAIL_R") or pitch_deg > cmd.params.get_float(
        "FD_FAIL_P"
    ):
        reason = f"attitude failure (roll {roll_deg:.0f}, pitch {pitch_deg:.0f} deg)"
    elif cmd.collision_checker is not None and cmd.armed and not state.on_ground:
        try:
            reason = cmd.collision_checker(state.pos_ned_m, state.euler_rad.yaw)
        except Exception:  # a broken checker must not stop the physics thread
            log.exception("collision checker failed")
            reason = None
        if reason:
            reason = f"collision: {reason}"
    if reason is None:
        return
    cmd.crashed = True
    if not state.crashed:
        try:
            cmd.sim.crash(reason)
        except AircraftError:
            log.exception("sim.crash failed")
    cmd._say(Severity.EMERGENCY, f"Crash detected: {reason}")
    if cmd.armed:
        cmd._disarm("crash detection")


def check_ground(cmd: "Commander", state: VehicleState) -> None:
    if state.on_ground and cmd._taken_off:
        if cmd._ground_since_sim_s is None:
            cmd._ground_since_sim_s = state.time_s
            cmd._say(Severity.INFO, "Landing detected")
        delay_s = cmd.params.get_float("COM_DISARM_LAND")
        if delay_s >= 0 and state.time_s - cmd._ground_since_sim_s >= delay_s:
            cmd._disarm("auto disarm on land")
        return
    if not state.on_ground:
        cmd._ground_since_sim_s = None
        return
    delay_s = cmd.params.get_float("COM_DISARM_PRFLT")
    if not cmd._taken_off and delay_s >= 0 and state.time_s - cmd._armed_sim_s >= delay_s:
        cmd._disarm(f"auto disarm: no takeoff within {delay_s:g} s")


def check_failsafes(cmd: "Commander", state: VehicleState, wall_s: float) -> None:
    flying = not state.on_ground
    latches = cmd._latches
    # Offboard setpoint loss -> HOLD, then LAND if nobody takes over.
    if cmd.mode == Px4Mode.OFFBOARD:
        lost_after_s = cmd.params.get_float("COM_OF_LOSS_T")
        if wall_s - cmd._offboard_sp_wall_s > lost_after_s:
            cmd._enter_hold("Failsafe: offboard setpoints lost")
            latches.offboard_lost_wall_s = wall_s
    elif (
        cmd.mode == Px4Mode.HOLD
        and latches.offboard_lost_wall_s is not None
        and wall_s - latches.offboard_lost_wall_s > cmd.params.get_float("SIM_OBL_LAND_T")
    ):
        latches.offboard_lost_wall_s = None
        if flying:
            cmd._enter_land("Failsafe: no offboard control")
    # Ground-station link loss.
    last_hb_s = cmd._last_gcs_heartbeat_wall_s
    if last_hb_s is not None:
        lost = wall_s - last_hb_s > cmd.params.get("COM_DL_LOSS_T")
        if lost and not latches.gcs_lost:
            latches.gcs_lost = True
            _act_on_link_loss(cmd, flying)
        elif not lost and latches.gcs_lost:
            latches.gcs_lost = False
            cmd._say(Severity.INFO, "Data link regained")
    # Battery.
    remaining = state.battery.remaining_frac
    if cmd.params.get("COM_LOW_BAT_ACT") == 0:
        if remaining <= cmd.params.get_float("BAT_LOW_THR") and not latches.battery_low:
            latches.battery_low = True
            cmd._say(Severity.WARNING, f"Low battery: {remaining:.0%}")
        return
    if remaining <= cmd.params.get_float("BAT_CRIT_THR") and not latches.battery_critical:
        latches.battery_critical = latches.battery_low = True
        if flying and cmd.mode != Px4Mode.LAND:
            cmd._enter_land(f"Failsafe: battery critical ({remaining:.0%})")
        else:
            cmd._say(Severity.CRITICAL, f"Battery critical: {remaining:.0%}")
    elif remaining <= cmd.params.get_float("BAT_LOW_THR") and not latches.battery_low:
        latches.battery_low = True
        if flying and cmd.mode not in (Px4Mode.RTL, Px4Mode.LAND):
            cmd._enter_rtl(f"Failsafe: battery low ({remaining:.0%})")
        else:
            cmd._say(Severity.WARNING, f"Low battery: {remaining:.0%}")


def _act_on_link_loss(cmd: "Commander", flying: bool) -> None:
    action = cmd.params.get("NAV_DLL_ACT")
    if not flying or action == 0 or cmd.mode in (Px4Mode.LAND, Px4Mode.RTL):
        cmd._say(Severity.WARNING, "Data link lost")
        return
    if action == 1:
        cmd._enter_hold("Failsafe: data link lost")
    elif action == 2:
        cmd._enter_rtl("Failsafe: data link lost")
    else:
        cmd._enter_land("Failsafe: data link lost")
