"""Inject a GPS failure in flight behind SYS_FAILURE_EN (as MAVSDK-Python's
failure_injection example) and see the global position lost, then restore it and land."""

from typing import Any

from common import first, land, run, take_off
from mavsdk.asyncio.plugins.failure import FailureAsync, FailureType, FailureUnit
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync


async def body(system: Any) -> None:
    telemetry = TelemetryAsync(system)
    print("-- SYS_FAILURE_EN 1", flush=True)
    await ParamAsync(system).set_param_int("SYS_FAILURE_EN", 1)
    # MAVSDK 4.1's failure plugin reads SYS_FAILURE_EN when it is created (and misses a
    # later change), so it is created after the parameter is set.
    failure = FailureAsync(system)
    await take_off(system, 5.0)
    print("-- injecting: GPS off", flush=True)
    await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
    await first(
        telemetry.subscribe_health(),
        lambda h: not h.is_global_position_ok,
        30,
        "the global position lost",
    )
    mode = await anext(telemetry.subscribe_flight_mode())
    print(f"-- global position lost; mode {mode.name}", flush=True)
    print("-- restoring: GPS ok", flush=True)
    await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OK, 0)
    await first(
        telemetry.subscribe_health(),
        lambda h: h.is_global_position_ok,
        30,
        "the global position back",
    )
    await land(system)


if __name__ == "__main__":
    run(body)
