"""The vehicle's version, identification and product (as MAVSDK-Python's info/version
example), from AUTOPILOT_VERSION."""

from typing import Any

from common import check, run
from mavsdk.asyncio.plugins.info import InfoAsync


async def body(system: Any) -> None:
    info = InfoAsync(system)
    version = await info.get_version()
    print(
        f"-- flight software {version.flight_sw_major}.{version.flight_sw_minor}."
        f"{version.flight_sw_patch} ({version.flight_sw_version_type.name})",
        flush=True,
    )
    check(version.flight_sw_major >= 1, "a flight software version")
    identification = await info.get_identification()
    print(f"-- hardware uid {identification.hardware_uid}", flush=True)
    product = await info.get_product()
    print(f"-- product {product.vendor_name!r} {product.product_name!r}", flush=True)


if __name__ == "__main__":
    run(body)
