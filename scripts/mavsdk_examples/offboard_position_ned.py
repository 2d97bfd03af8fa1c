"""Offboard in local NED positions: a square's corners, each held (as MAVSDK-Python's
offboard_position_ned example), and land."""

import asyncio
import math
from typing import Any

from common import ExampleFailed, land, run, take_off
from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

CORNERS = [
    (0.0, 0.0, -5.0, 0.0),
    (5.0, 0.0, -5.0, 90.0),
    (5.0, 5.0, -6.0, 180.0),
    (0.0, 5.0, -5.0, 270.0),
]


async def body(system: Any) -> None:
    offboard, telemetry = OffboardAsync(system), TelemetryAsync(system)
    await take_off(system, 5.0)
    await offboard.set_position_ned(PositionNedYaw(0.0, 0.0, -5.0, 0.0))
    await offboard.start()
    for north, east, down, yaw in CORNERS:
        print(f"-- go to {north:g} m N, {east:g} m E, {-down:g} m up, yaw {yaw:g}", flush=True)
        await offboard.set_position_ned(PositionNedYaw(north, east, down, yaw))
        try:
            async with asyncio.timeout(30):
                async for pv in telemetry.subscribe_position_velocity_ned():
                    p = pv.position
                    if math.dist((p.north_m, p.east_m, p.down_m), (north, east, down)) < 0.5:
                        break
        except TimeoutError:
            raise ExampleFailed(f"corner ({north}, {east}, {down}) not reached in 30 s") from None
    await offboard.stop()
    await land(system)


if __name__ == "__main__":
    run(body)
