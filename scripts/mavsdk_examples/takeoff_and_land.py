"""Arm, take off, hover a little, land (as MAVSDK-Python's takeoff_and_land example)."""

import asyncio
from typing import Any

from common import check, land, run, take_off
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync


async def body(system: Any) -> None:
    await take_off(system, 5.0)
    await asyncio.sleep(2.0)
    position = await anext(TelemetryAsync(system).subscribe_position())
    check(
        abs(position.relative_altitude_m - 5.0) < 0.6,
        f"hovering at {position.relative_altitude_m:.2f} m, not 5 m",
    )
    await land(system)


if __name__ == "__main__":
    run(body)
