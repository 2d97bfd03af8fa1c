"""Fly with MANUAL_CONTROL sticks in position control (as MAVSDK-Python's
manual_control example): centred sticks hold, pitch forward flies forward, then land."""

import asyncio
import math
from typing import Any

from common import check, land, run, take_off
from mavsdk.asyncio.plugins.manual_control import ManualControlAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

RATE_HZ = 20.0


async def send_sticks(manual: Any, sticks: list[float], duration_s: float) -> None:
    """x forward, y right, z throttle (0.5 centred in position control), r yaw."""
    for _ in range(int(duration_s * RATE_HZ)):
        await manual.set_manual_control_input(*sticks)
        await asyncio.sleep(1.0 / RATE_HZ)


async def body(system: Any) -> None:
    manual, telemetry = ManualControlAsync(system), TelemetryAsync(system)
    await take_off(system, 5.0)
    print("-- position control, sticks centred", flush=True)
    await send_sticks(manual, [0.0, 0.0, 0.5, 0.0], 0.5)
    await manual.start_position_control()
    await send_sticks(manual, [0.0, 0.0, 0.5, 0.0], 2.0)
    start = (await anext(telemetry.subscribe_position_velocity_ned())).position
    print("-- pitch forward half way for 4 s", flush=True)
    await send_sticks(manual, [0.5, 0.0, 0.5, 0.0], 4.0)
    await send_sticks(manual, [0.0, 0.0, 0.5, 0.0], 2.0)
    end = (await anext(telemetry.subscribe_position_velocity_ned())).position
    yaw = math.radians((await anext(telemetry.subscribe_attitude_euler())).yaw_deg)
    forward_m = (end.north_m - start.north_m) * math.cos(yaw) + (
        end.east_m - start.east_m
    ) * math.sin(yaw)
    print(
        f"-- flew {forward_m:.1f} m forward, altitude change {start.down_m - end.down_m:+.2f} m",
        flush=True,
    )
    check(forward_m > 2.0, f"forward {forward_m:.1f} m with the pitch stick forward")
    check(abs(end.down_m - start.down_m) < 1.0, "altitude held with the throttle centred")
    await land(system)


if __name__ == "__main__":
    run(body)
