"""Upload a polygon inclusion fence around home (as MAVSDK-Python's geofence example),
read it back, then fly out of it and see PX4's reaction (GF_ACTION 2, hold by default)."""

import contextlib
from typing import Any

from common import check, distance_m, first, land, offset_deg, run, take_off
from mavsdk.asyncio.plugins.geofence import FenceType, GeofenceAsync, GeofenceData
from mavsdk.asyncio.plugins.geofence import Point as FencePoint
from mavsdk.asyncio.plugins.geofence import Polygon as FencePolygon
from mavsdk.asyncio.plugins.offboard import OffboardAsync, OffboardError, VelocityNedYaw
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync

HALF_SIDE_M = 10.0


async def body(system: Any) -> None:
    fence, telemetry = GeofenceAsync(system), TelemetryAsync(system)
    home = await anext(telemetry.subscribe_home())
    corners = []
    for north, east in [(1, 1), (1, -1), (-1, -1), (-1, 1)]:
        dlat, dlon = offset_deg(home.latitude_deg, north * HALF_SIDE_M, east * HALF_SIDE_M)
        corners.append(FencePoint(home.latitude_deg + dlat, home.longitude_deg + dlon))
    print("-- uploading a 20 m square inclusion fence", flush=True)
    await fence.upload_geofence(GeofenceData([FencePolygon(corners, FenceType.INCLUSION)], []))
    back = await fence.download_geofence()
    check(
        len(back.polygons) == 1 and len(back.polygons[0].points) == 4,
        f"downloaded {len(back.polygons)} polygons",
    )
    await take_off(system, 5.0)
    print("-- flying north out of the fence", flush=True)
    offboard = OffboardAsync(system)
    await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
    await offboard.start()
    await offboard.set_velocity_ned(VelocityNedYaw(3.0, 0.0, 0.0, 0.0))
    mode = await first(
        telemetry.subscribe_flight_mode(),
        lambda m: m != FlightMode.OFFBOARD and m != FlightMode.UNKNOWN,
        30,
        "a breach action (leaving OFFBOARD)",
    )
    position = await anext(telemetry.subscribe_position())
    away_m = distance_m(
        home.latitude_deg, home.longitude_deg, position.latitude_deg, position.longitude_deg
    )
    print(f"-- breach: mode {mode.name}, {away_m:.1f} m from home", flush=True)
    check(mode == FlightMode.HOLD, f"PX4's GF_ACTION 2 holds, but the mode is {mode.name}")
    check(away_m < HALF_SIDE_M + 5.0, f"stopped {away_m:.1f} m from home, far past the fence")
    with contextlib.suppress(OffboardError):  # the breach action already left offboard
        await offboard.stop()
    await land(system)


if __name__ == "__main__":
    run(body)
