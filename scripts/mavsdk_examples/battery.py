"""Watch the battery (as MAVSDK-Python's battery example): sane readings, and a charge
that goes down, not up, while hovering."""

import asyncio
from typing import Any

from common import check, first, land, run, take_off
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync


async def body(system: Any) -> None:
    telemetry = TelemetryAsync(system)
    before = await first(telemetry.subscribe_battery(), lambda _: True, 10, "battery")
    print(f"-- battery {before.voltage_v:.2f} V, {before.remaining_percent:.1f} %", flush=True)
    check(before.voltage_v > 10.0 and 0.0 < before.remaining_percent <= 100.0, "battery sane")
    await take_off(system, 3.0)
    await asyncio.sleep(5.0)
    after = await first(telemetry.subscribe_battery(), lambda _: True, 10, "battery")
    print(
        f"-- after hovering {after.voltage_v:.2f} V, {after.remaining_percent:.1f} %, "
        f"{after.current_battery_a:.1f} A",
        flush=True,
    )
    check(after.remaining_percent <= before.remaining_percent, "the charge did not go up")
    check(after.current_battery_a > 1.0, "a hover current drawn")
    await land(system)


if __name__ == "__main__":
    run(body)
