"""The demo flight: take off to 2 m, hover, fly a short velocity pattern, land.

Runs the M100 model in the in-process lockstep simulator (JSBSim + the
PX4-style controller) as fast as it can, printing a telemetry line about
twice a second of simulated time.

Usage: .venv/bin/python scripts/demo.py [--seed N] [--wind-east-mps V]
"""

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # also from a bare checkout

from aircraft.frames import Frd, Ned
from aircraft.setpoints import Land, Setpoint, Takeoff, VelocityBody, VelocityNed
from aircraft.simulator import SimConfig, Simulator, Wind
from aircraft.state import VehicleState

TELEMETRY_PERIOD_S = 0.5

# (what, setpoint, how long to hold it in simulated seconds)
PLAN: tuple[tuple[str, Setpoint, float], ...] = (
    ("take off to 2 m", Takeoff(alt_m=2.0), 6.0),
    ("hover", VelocityNed(Ned(0.0, 0.0, 0.0), yaw_rad=0.0), 3.0),
    ("north 2 m/s", VelocityNed(Ned(2.0, 0.0, 0.0), yaw_rad=0.0), 3.0),
    ("east 2 m/s, turn to face east", VelocityNed(Ned(0.0, 2.0, 0.0), yaw_rad=math.pi / 2), 3.0),
    ("body forward 1.5 m/s, yaw 30 deg/s", VelocityBody(Frd(1.5, 0.0, 0.0), math.radians(30)), 4.0),
    ("body right 1 m/s, climb 0.5 m/s", VelocityBody(Frd(0.0, 1.0, -0.5), 0.0), 2.0),
    ("stop", VelocityNed(Ned(0.0, 0.0, 0.0), yaw_rad=math.pi / 2), 2.0),
    ("land", Land(), 6.0),
)


def telemetry(s: VehicleState) -> str:
    p, v, e, b = s.pos_ned_m, s.vel_ned_mps, s.euler_rad, s.battery
    flags = ("armed " if s.armed else "disarmed ") + ("on ground" if s.on_ground else "airborne")
    return (
        f"t {s.time_s:5.1f} s | pos N {p.north:6.2f} E {p.east:6.2f} D {p.down:6.2f} m"
        f" | vel N {v.north:5.2f} E {v.east:5.2f} D {v.down:5.2f} m/s"
        f" | roll {math.degrees(e.roll):5.1f} pitch {math.degrees(e.pitch):5.1f}"
        f" yaw {math.degrees(e.yaw):6.1f} deg"
        f" | batt {b.voltage_v:5.2f} V {b.current_a:5.1f} A {100.0 * b.remaining_frac:5.1f} %"
        f" | {flags}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--wind-east-mps", type=float, default=0.0, help="steady wind toward east")
    args = ap.parse_args()
    wall0 = time.perf_counter()
    sim = Simulator(SimConfig())
    state = sim.reset(seed=args.seed, wind=Wind(vel_ned_mps=Ned(0.0, args.wind_east_mps, 0.0)))
    print(telemetry(state))
    sim.arm()
    for what, setpoint, hold_s in PLAN:
        print(f"-- {what}")
        sim.set_setpoint(setpoint)
        for _ in range(round(hold_s / TELEMETRY_PERIOD_S)):
            state = sim.step(TELEMETRY_PERIOD_S)
            print(telemetry(state))
    sim.disarm()
    print(telemetry(sim.state))
    print(
        f"-- done: {state.time_s:.1f} s simulated in {time.perf_counter() - wall0:.2f} s wall,"
        f" landed {'yes' if state.on_ground else 'NO'},"
        f" {state.battery.used_mah:.0f} mAh used"
    )
    sim.close()


if __name__ == "__main__":
    main()
