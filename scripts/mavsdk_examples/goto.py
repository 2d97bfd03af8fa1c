"""Fly to a global position with goto_location (as MAVSDK-Python's goto example), and
land there."""

from typing import Any

from common import check, distance_m, first, land, offset_deg, run, take_off
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync


async def body(system: Any) -> None:
    telemetry = TelemetryAsync(system)
    home = await anext(telemetry.subscribe_home())
    await take_off(system, 5.0)
    dlat, dlon = offset_deg(home.latitude_deg, 20.0, 10.0)
    lat, lon = home.latitude_deg + dlat, home.longitude_deg + dlon
    alt_amsl_m = home.absolute_altitude_m + 8.0
    print("-- goto 20 m N, 10 m E, 8 m up", flush=True)
    await ActionAsync(system).goto_location(lat, lon, alt_amsl_m, 0.0)
    there = await first(
        telemetry.subscribe_position(),
        lambda p: (
            distance_m(lat, lon, p.latitude_deg, p.longitude_deg) < 1.0
            and abs(p.absolute_altitude_m - alt_amsl_m) < 0.7
        ),
        60,
        "the goto target within 1 m",
    )
    check(there.relative_altitude_m > 6.0, "at altitude")
    await land(system)


if __name__ == "__main__":
    run(body)
