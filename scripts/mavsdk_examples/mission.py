"""A mission of waypoints, flown to its end and followed by a return to launch (as
MAVSDK-Python's mission example), with the progress MAVSDK reports."""

import math
from typing import Any

from common import check, distance_m, first, offset_deg, run
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mission import MissionAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.mission import MissionItem, MissionPlan

NAN = math.nan
LEGS_M = [(15.0, 0.0), (15.0, 15.0), (0.0, 15.0)]  # north, east of home


def waypoint(lat: float, lon: float, alt_m: float) -> MissionItem:
    return MissionItem(
        lat, lon, alt_m, 5.0, True, NAN, NAN, MissionItem.CameraAction.NONE, NAN, NAN, 1.0,
        NAN, NAN, MissionItem.VehicleAction.NONE,
    )  # fmt: skip


async def body(system: Any) -> None:
    mission, telemetry = MissionAsync(system), TelemetryAsync(system)
    home = await anext(telemetry.subscribe_home())
    items = []
    for north, east in LEGS_M:
        dlat, dlon = offset_deg(home.latitude_deg, north, east)
        items.append(waypoint(home.latitude_deg + dlat, home.longitude_deg + dlon, 10.0))
    await mission.set_return_to_launch_after_mission(True)
    print(f"-- uploading {len(items)} waypoints", flush=True)
    await mission.upload_mission(MissionPlan(items))
    print("-- arming, starting the mission", flush=True)
    await ActionAsync(system).arm()
    await mission.start_mission()
    seen: set[int] = set()

    def at_end(p: Any) -> bool:
        seen.add(p.current)
        return bool(p.current == p.total)

    progress = await first(mission.subscribe_mission_progress(), at_end, 180, "the mission's end")
    print(f"-- progress {progress.current}/{progress.total}, seen {sorted(seen)}", flush=True)
    check(progress.total == len(items), f"total {progress.total}, not {len(items)}")
    check(await mission.is_mission_finished(), "is_mission_finished() is False at the end")
    print("-- returning to launch", flush=True)
    await first(telemetry.subscribe_in_air(), lambda in_air: not in_air, 120, "landed at home")
    position = await anext(telemetry.subscribe_position())
    away_m = distance_m(
        home.latitude_deg, home.longitude_deg, position.latitude_deg, position.longitude_deg
    )
    check(away_m < 2.0, f"landed {away_m:.1f} m from home")


if __name__ == "__main__":
    run(body)
