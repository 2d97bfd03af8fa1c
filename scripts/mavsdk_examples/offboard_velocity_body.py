"""Offboard in body-frame velocities: forward, then a turn while flying, then stop (as
MAVSDK-Python's offboard_velocity_body example), and land."""

import asyncio
import contextlib
import math
from typing import Any

from common import check, land, run, take_off
from mavsdk.asyncio.plugins.offboard import OffboardAsync, VelocityBodyYawspeed
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync


async def body(system: Any) -> None:
    offboard, telemetry = OffboardAsync(system), TelemetryAsync(system)
    await take_off(system, 5.0)
    start = await anext(telemetry.subscribe_position_velocity_ned())
    yaw0 = (await anext(telemetry.subscribe_attitude_euler())).yaw_deg
    print("-- offboard: a setpoint first, then start", flush=True)
    await offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
    await offboard.start()
    print("-- forward 2 m/s", flush=True)
    await offboard.set_velocity_body(VelocityBodyYawspeed(2.0, 0.0, 0.0, 0.0))
    await asyncio.sleep(4.0)
    moved = await anext(telemetry.subscribe_position_velocity_ned())
    dn = moved.position.north_m - start.position.north_m
    de = moved.position.east_m - start.position.east_m
    heading = math.radians(yaw0)
    forward_m = dn * math.cos(heading) + de * math.sin(heading)
    check(forward_m > 3.0, f"forward {forward_m:.1f} m after 4 s at 2 m/s")
    print("-- turning at 30 deg/s while flying", flush=True)
    await offboard.set_velocity_body(VelocityBodyYawspeed(1.0, 0.0, 0.0, 30.0))
    turned = 0.0  # unwrapped, from successive attitude samples
    last = yaw0
    with contextlib.suppress(TimeoutError):
        async with asyncio.timeout(3.0):
            async for euler in telemetry.subscribe_attitude_euler():
                turned += (euler.yaw_deg - last + 180.0) % 360.0 - 180.0
                last = euler.yaw_deg
    rate = await anext(telemetry.subscribe_attitude_angular_velocity_body())
    print(
        f"-- turned {turned:.0f} deg, yaw rate {math.degrees(rate.yaw_rad_s):.0f} deg/s", flush=True
    )
    check(turned > 20.0, f"turned {turned:.0f} deg in 3 s at 30 deg/s")
    check(abs(math.degrees(rate.yaw_rad_s) - 30.0) < 6.0, "the yaw rate 30 deg/s")
    print("-- stop", flush=True)
    await offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
    await asyncio.sleep(2.0)
    await offboard.stop()
    await land(system)


if __name__ == "__main__":
    run(body)
