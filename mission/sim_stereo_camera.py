"""A simulated stereo camera beside a running SITL vehicle (the SITL streams mono only).

``SimStereoCamera(vehicle, scene)`` renders the rectified pair of ``sim_camera`` (left =
the spec's forward camera at the body origin, right = ``baseline_m`` to its right) from
the vehicle's ground-truth pose at ``frame_rate_hz`` of simulated time, in a worker
thread, and serves the two images on two ``sim_camera.stream.CameraStream`` servers
with identical stamps (simulated time). ``MavsdkPlatform`` reads them as a stereo
camera: ``MavsdkConfig(camera_url=cam.left_url, right_camera_url=cam.right_url,
stereo=cam.calibration)``.

It stands in for what a real stereo camera (or the SITL's camera component, if it grew
a second stream) would provide; nothing in the mission reads the pose it renders from.
"""

import asyncio
import contextlib
import logging
import math
from typing import Any

from mission.errors import MissionConfigError
from mission.vision import StereoCalibration
from sim_camera.camera import PinholeCamera, StereoRig
from sim_camera.render import Renderer
from sim_camera.scene import Scene
from sim_camera.stream import CameraStream

log = logging.getLogger(__name__)


class SimStereoCamera:
    """Use ``async with``; ``vehicle`` is an ``aircraft.sitl.vehicle.SitlVehicle`` (started)."""

    def __init__(
        self,
        vehicle: Any,
        scene: Scene,
        camera: PinholeCamera | None = None,
        baseline_m: float = 0.15,
        frame_rate_hz: float = 15.0,
    ) -> None:
        if not isinstance(scene, Scene):
            raise MissionConfigError("SimStereoCamera needs a sim_camera Scene")
        if not (math.isfinite(frame_rate_hz) and 0.1 <= frame_rate_hz <= 60.0):
            raise MissionConfigError(f"frame rate must be in [0.1, 60] Hz, got {frame_rate_hz}")
        self._vehicle = vehicle
        self._rig = StereoRig(camera or PinholeCamera(), baseline_m)
        self._renderer = Renderer(scene, self._rig.camera)
        self._period_s = 1.0 / frame_rate_hz
        self._left = CameraStream()
        self._right = CameraStream()
        self._task: asyncio.Task | None = None
        self.pairs_published = 0

    @property
    def calibration(self) -> StereoCalibration:
        return StereoCalibration(self._rig.fx_px, self._rig.baseline_m)

    @property
    def left_url(self) -> str:
        return self._left.url

    @property
    def right_url(self) -> str:
        return self._right.url

    async def __aenter__(self) -> "SimStereoCamera":
        await self._left.start()
        await self._right.start()
        self._task = asyncio.create_task(self._run(), name="sim-stereo-camera")
        return self

    async def __aexit__(self, *exc_info: object) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
        await self._left.stop()
        await self._right.stop()

    def _render(self, state: Any) -> tuple[Any, Any]:
        pair = self._renderer.render_stereo(
            self._rig, state.pos_ned_m, state.euler_rad, ground_truth=False
        )
        return pair.left.image_bgr, pair.right.image_bgr

    async def _run(self) -> None:
        last_s = -math.inf
        while True:
            snap = self._vehicle.snapshot
            if snap is None or snap.state.time_s < last_s + self._period_s:
                await asyncio.sleep(0.005)
                continue
            state = snap.state
            left, right = await asyncio.to_thread(self._render, state)
            await self._left.publish(state.time_s, left)
            await self._right.publish(state.time_s, right)
            self.pairs_published += 1
            last_s = state.time_s
