"""Benchmark of the lockstep simulator (prints figures, asserts nothing).

In one run, on one core:
  * bare JSBSim stepping the M100 model (no controller: only FGFDMExec.run),
  * the closed loop (JSBSim + the FCS inner loops + the Python outer loop + battery),
    once in long steps and once in 20 ms slices with a VehicleState each slice (as the SITL),
  * their steps per second, real-time factors and ratios,
  * the hover endurance on a full TB47D, with no payload and with 0.5 and 1 kg.

Usage: .venv/bin/python scripts/bench_sim.py [--quick]
"""

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # also from a bare checkout

from aircraft.frames import Ned
from aircraft.model import load_fdm
from aircraft.properties import IC_H_AGL_M, PropertyIO
from aircraft.setpoints import Takeoff, VelocityNed
from aircraft.simulator import GEAR_HEIGHT_M, SimConfig, Simulator

PHYSICS_HZ = 400.0
DJI_HOVER_MIN = {0.0: 22.0, 0.5: 17.0, 1.0: 13.0}  # DJI, TB47D


def bare_steps_per_s(n_steps: int) -> float:
    fdm = load_fdm(PHYSICS_HZ)
    PropertyIO(fdm).write(IC_H_AGL_M, GEAR_HEIGHT_M)
    fdm.run_ic()
    run = fdm.run
    t0 = time.perf_counter()
    for _ in range(n_steps):
        run()
    return n_steps / (time.perf_counter() - t0)


def flying_sim() -> Simulator:
    sim = Simulator(SimConfig(physics_hz=PHYSICS_HZ))
    sim.arm()
    sim.set_setpoint(Takeoff(alt_m=2.0))
    sim.step(3.0)
    sim.set_setpoint(VelocityNed(Ned(2.0, 1.0, 0.0), yaw_rad=0.5))
    return sim


def closed_loop_steps_per_s(sim_s: float, slice_s: float | None) -> float:
    sim = flying_sim()
    n_steps = round(sim_s * PHYSICS_HZ)
    t0 = time.perf_counter()
    if slice_s is None:
        sim.step(sim_s)
    else:
        for _ in range(round(sim_s / slice_s)):
            sim.step(slice_s)
    return n_steps / (time.perf_counter() - t0)


def hover_endurance_min(payload_kg: float) -> tuple[float, float, float]:
    """Minutes of hover at 2 m from a full pack until it is empty or at cut-off voltage."""
    sim = Simulator(SimConfig(physics_hz=PHYSICS_HZ, payload_kg=payload_kg))
    sim.arm()
    sim.set_setpoint(Takeoff(alt_m=2.0))
    s = sim.step(10.0)
    mid_current_a = 0.0
    while s.battery.remaining_frac > 0.0 and s.time_s < 3600.0:
        s = sim.step(1.0)
        if s.battery.remaining_frac > 0.5:
            mid_current_a = s.battery.current_a
        cutoff_v = sim.config.battery.cells_series * sim.config.battery.cutoff_cell_v
        if s.battery.voltage_v < cutoff_v:
            break
    return s.time_s / 60.0, mid_current_a, s.battery.voltage_v


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs, no endurance")
    args = ap.parse_args()
    sim_s = 30.0 if args.quick else 120.0
    n_bare = round(sim_s * PHYSICS_HZ)

    bare = bare_steps_per_s(n_bare)
    closed = closed_loop_steps_per_s(sim_s, None)
    sliced = closed_loop_steps_per_s(sim_s, 0.02)
    print(
        f"physics {PHYSICS_HZ:.0f} Hz, outer loop {SimConfig().ctrl_hz:.0f} Hz, {sim_s:.0f} s simulated each"
    )
    for name, sps in (
        ("bare JSBSim (same model)", bare),
        ("closed loop, one long step", closed),
        ("closed loop, 20 ms slices + state", sliced),
    ):
        print(
            f"  {name:36s} {sps:10.0f} steps/s  {sps / PHYSICS_HZ:7.1f} x real time"
            f"  ratio to bare {sps / bare:5.2f}"
        )
    if args.quick:
        return
    print("hover endurance at 2 m, full TB47D (until empty or 3.3 V/cell under load)")
    for payload_kg, dji_min in DJI_HOVER_MIN.items():
        t0 = time.perf_counter()
        minutes, current_a, end_v = hover_endurance_min(payload_kg)
        wall_s = time.perf_counter() - t0
        print(
            f"  payload {payload_kg:3.1f} kg: {minutes:5.1f} min (DJI {dji_min:4.1f} min,"
            f" {100.0 * (minutes / dji_min - 1.0):+5.1f} %), hover current {current_a:4.1f} A"
            f" at half charge, end {end_v:4.1f} V, {wall_s:4.1f} s wall"
        )


if __name__ == "__main__":
    main()
