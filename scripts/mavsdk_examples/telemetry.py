"""Read the telemetry streams (as MAVSDK-Python's telemetry example): position, GPS,
battery, flight mode, attitude, in air; each checked for sense."""

import math
from typing import Any

from common import check, first, run
from mavsdk.asyncio.plugins.telemetry import FixType, TelemetryAsync


async def body(system: Any) -> None:
    telemetry = TelemetryAsync(system)
    home = await first(telemetry.subscribe_home(), lambda _: True, 10, "home")
    position = await first(telemetry.subscribe_position(), lambda _: True, 10, "position")
    print(
        f"-- position {position.latitude_deg:.6f}, {position.longitude_deg:.6f}, "
        f"{position.relative_altitude_m:.2f} m",
        flush=True,
    )
    check(abs(position.latitude_deg - home.latitude_deg) < 1e-4, "position at home")
    check(abs(position.relative_altitude_m) < 0.5, "on the ground")
    gps = await first(telemetry.subscribe_gps_info(), lambda _: True, 10, "gps info")
    print(f"-- gps {gps.num_satellites} satellites, fix {gps.fix_type.name}", flush=True)
    check(gps.fix_type >= FixType.FIX_3D and gps.num_satellites > 5, "a 3D fix")
    battery = await first(telemetry.subscribe_battery(), lambda _: True, 10, "battery")
    print(f"-- battery {battery.voltage_v:.2f} V, {battery.remaining_percent:.0f} %", flush=True)
    check(battery.voltage_v > 10.0 and 0.0 < battery.remaining_percent <= 100.0, "battery")
    mode = await first(telemetry.subscribe_flight_mode(), lambda _: True, 10, "flight mode")
    print(f"-- flight mode {mode.name}", flush=True)
    euler = await first(telemetry.subscribe_attitude_euler(), lambda _: True, 10, "attitude")
    check(
        all(math.isfinite(v) for v in (euler.roll_deg, euler.pitch_deg, euler.yaw_deg)),
        "attitude finite",
    )
    in_air = await first(telemetry.subscribe_in_air(), lambda _: True, 10, "in air")
    check(not in_air, "not in air on the ground")


if __name__ == "__main__":
    run(body)
