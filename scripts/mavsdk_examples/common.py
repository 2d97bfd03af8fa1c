"""What every example program here shares: connect by URL (MAVSDK 4, ``mavsdk.asyncio``),
wait for a healthy vehicle, take off, land, and wait for telemetry with a timeout.

Each example is a program of its own, in the spirit of one of MAVSDK-Python's
``examples/`` (written for this project, not copied): run it with the connection URL,

    .venv/bin/python scripts/mavsdk_examples/takeoff_and_land.py udpin://0.0.0.0:14540

and it exits 0 when what the example does came out as PX4 would have it, 1 with a
``FAIL: ...`` line when it did not. scripts/run_mavsdk_examples.py runs them all.
"""

import asyncio
import contextlib
import math
import sys
from collections.abc import AsyncIterator, Awaitable, Callable
from typing import Any, TypeVar

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState, TelemetryAsync

T = TypeVar("T")
DEFAULT_URL = "udpin://0.0.0.0:14540"  # PX4 SITL's API link, as MAVSDK's examples use
EARTH_RADIUS_M = 6_371_000.0


class ExampleFailed(Exception):
    """What the example did came out otherwise than expected."""


def check(ok: bool, what: str) -> None:
    if not ok:
        raise ExampleFailed(what)


async def first(
    stream: AsyncIterator[T], predicate: Callable[[T], bool], timeout_s: float, what: str
) -> T:
    """The first item of a MAVSDK subscription that satisfies ``predicate``."""
    try:
        async with contextlib.aclosing(stream), asyncio.timeout(timeout_s):  # type: ignore[type-var]
            async for item in stream:
                if predicate(item):
                    return item
    except TimeoutError:
        raise ExampleFailed(f"{what}: not within {timeout_s:g} s") from None
    raise ExampleFailed(f"{what}: the subscription ended")


@contextlib.asynccontextmanager
async def connect(url: str, timeout_s: float = 20.0) -> AsyncIterator[Any]:
    """MAVSDK as a ground station on ``url``; yields the first autopilot, once healthy."""
    mav = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await mav.add_any_connection(url)
        system = await mav.first_autopilot(timeout_s=timeout_s)
        check(system is not None, f"no autopilot at {url} within {timeout_s:g} s")
        print(f"-- connected to {url}", flush=True)
        await first(
            TelemetryAsync(system).subscribe_health(),
            lambda h: h.is_global_position_ok and h.is_home_position_ok and h.is_armable,
            timeout_s,
            "a healthy vehicle (global position, home, armable)",
        )
        yield system
    finally:
        mav.destroy()


async def take_off(system: Any, alt_m: float = 5.0) -> None:
    action, telemetry = ActionAsync(system), TelemetryAsync(system)
    await action.set_takeoff_altitude(alt_m)
    print("-- arming", flush=True)
    await action.arm()
    print(f"-- taking off to {alt_m:g} m", flush=True)
    await action.takeoff()
    await first(
        telemetry.subscribe_position(),
        lambda p: p.relative_altitude_m > alt_m - 0.5,
        60,
        f"climb to {alt_m:g} m",
    )
    await first(
        telemetry.subscribe_flight_mode(),
        lambda m: m == FlightMode.HOLD,
        30,
        "HOLD after the takeoff",
    )


async def land(system: Any) -> None:
    telemetry = TelemetryAsync(system)
    print("-- landing", flush=True)
    await ActionAsync(system).land()
    await first(
        telemetry.subscribe_landed_state(),
        lambda s: s == LandedState.ON_GROUND,
        90,
        "on the ground",
    )
    await first(telemetry.subscribe_armed(), lambda armed: not armed, 30, "disarmed after landing")


def offset_deg(lat_deg: float, north_m: float, east_m: float) -> tuple[float, float]:
    """(dlat, dlon) in degrees of a small offset north and east (a local flat earth)."""
    dlat = math.degrees(north_m / EARTH_RADIUS_M)
    dlon = math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(lat_deg))))
    return dlat, dlon


def distance_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Horizontal distance between two nearby points (a local flat earth)."""
    north = math.radians(lat2 - lat1) * EARTH_RADIUS_M
    east = math.radians(lon2 - lon1) * EARTH_RADIUS_M * math.cos(math.radians(lat1))
    return math.hypot(north, east)


def run(body: Callable[[Any], Awaitable[None]]) -> None:
    """Connect by the URL in argv[1] (default PX4 SITL's), run ``body(system)``, exit 0 if
    it came out as expected, 1 (with a ``FAIL:`` line) if not."""
    url = sys.argv[1] if len(sys.argv) > 1 else DEFAULT_URL

    async def main() -> None:
        async with connect(url) as system:
            await body(system)

    try:
        asyncio.run(main())
    except ExampleFailed as exc:
        print(f"FAIL: {exc}", flush=True)
        sys.exit(1)
    except Exception as exc:  # an error MAVSDK raised (ActionError, MissionError, ...)
        print(f"FAIL: {type(exc).__name__}: {exc}", flush=True)
        sys.exit(1)
    print("OK", flush=True)
