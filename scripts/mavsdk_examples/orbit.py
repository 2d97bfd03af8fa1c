"""Orbit a point with do_orbit (as MAVSDK-Python's orbit example): the radius held,
facing the centre, then land."""

import asyncio
from typing import Any

from common import check, distance_m, first, land, offset_deg, run, take_off
from mavsdk.asyncio.plugins.action import ActionAsync, OrbitYawBehavior
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

RADIUS_M = 10.0


async def body(system: Any) -> None:
    telemetry = TelemetryAsync(system)
    home = await anext(telemetry.subscribe_home())
    await take_off(system, 8.0)
    dlat, dlon = offset_deg(home.latitude_deg, 5.0, 0.0)
    lat, lon = home.latitude_deg + dlat, home.longitude_deg + dlon
    print(f"-- orbit, radius {RADIUS_M:g} m, 2 m/s, facing the centre", flush=True)
    await ActionAsync(system).do_orbit(
        RADIUS_M, 2.0, OrbitYawBehavior.HOLD_FRONT_TO_CIRCLE_CENTER, lat, lon,
        home.absolute_altitude_m + 8.0,
    )  # fmt: skip
    await first(
        telemetry.subscribe_position(),
        lambda p: abs(distance_m(lat, lon, p.latitude_deg, p.longitude_deg) - RADIUS_M) < 1.0,
        60,
        "on the circle",
    )
    await asyncio.sleep(2.0)  # settled on the circle
    radii = []
    async with asyncio.timeout(30):
        async for p in telemetry.subscribe_position():
            radii.append(distance_m(lat, lon, p.latitude_deg, p.longitude_deg))
            if len(radii) >= 50:
                break
    print(f"-- radius {min(radii):.2f} .. {max(radii):.2f} m", flush=True)
    check(all(abs(r - RADIUS_M) < 0.1 * RADIUS_M for r in radii), "the radius within 10 %")
    await land(system)


if __name__ == "__main__":
    run(body)
