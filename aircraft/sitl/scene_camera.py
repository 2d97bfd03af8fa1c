"""The vehicle's forward camera over a sim_camera scene, served as an MJPEG stream.

When the SITL is given a scene file it (1) renders the scene from the vehicle's pose at
``frame_rate_hz`` of simulated time and publishes each frame, stamped with its simulated
time, on a sim_camera.stream.CameraStream (MJPEG over HTTP on loopback); (2) advertises
that stream's URL in the MAVLink camera component; (3) uses the scene's
``first_collision`` as the crash checker (the floor is left to the simulator's own
ground contact). Rendering runs in a worker thread, never on the event loop.
"""

import asyncio
import contextlib
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aircraft.frames import Ned
from aircraft.sitl.errors import SitlConfigError
from aircraft.sitl.streams import Snapshot

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class SceneCameraConfig:
    scene_path: Path
    seed: int | None = None  # draws the scene's [[randomise]] fields
    frame_rate_hz: float = 15.0  # frames per second of simulated time
    width_px: int = 640
    height_px: int = 480
    hfov_deg: float = 60.0  # the spec's default camera (tasks.md)
    stream_port: int = 0  # 0: ephemeral

    def __post_init__(self) -> None:
        if not (math.isfinite(self.frame_rate_hz) and 0.1 <= self.frame_rate_hz <= 120.0):
            raise SitlConfigError(
                f"camera frame rate must be in [0.1, 120] Hz: {self.frame_rate_hz}"
            )


class SceneCamera:
    """Owns the scene, its renderer and the MJPEG stream. Start and stop on the event loop."""

    def __init__(self, config: SceneCameraConfig) -> None:
        from sim_camera.camera import PinholeCamera
        from sim_camera.render import Renderer
        from sim_camera.scene import load_scene

        self.config = config
        try:
            self.scene = load_scene(config.scene_path, seed=config.seed)
            self.camera = PinholeCamera(config.width_px, config.height_px, config.hfov_deg)
            self._renderer = Renderer(self.scene, self.camera)
        except Exception as exc:  # sim_camera's SceneError/CameraError: a config problem here
            raise SitlConfigError(f"scene {config.scene_path}: {exc}") from exc
        self._stream: Any = None
        self.frames_published = 0
        self.render_errors = 0

    @property
    def url(self) -> str:
        if self._stream is None:
            raise SitlConfigError("scene camera not started")
        return self._stream.url

    def collision(self, pos_ned_m: Ned, yaw_rad: float) -> str | None:
        """The crash checker: the scene object the vehicle's box touches (floor excluded)."""
        return self.scene.first_collision(pos_ned_m, yaw_rad, include_floor=False)

    async def start(self) -> None:
        from sim_camera.stream import CameraStream

        self._stream = CameraStream(port=self.config.stream_port)
        try:
            await self._stream.start()
        except Exception as exc:
            raise SitlConfigError(f"camera stream: {exc}") from exc

    async def stop(self) -> None:
        if self._stream is not None:
            await self._stream.stop()

    def _render(self, snap: Snapshot) -> Any:
        s = snap.state
        frame = self._renderer.render(
            s.pos_ned_m, s.euler_rad, ground_truth=False, sim_time_s=s.time_s
        )
        return frame.image_bgr

    async def run(self, snapshot: Any) -> None:
        """Render and publish frames until cancelled; ``snapshot()`` gives the latest state."""
        period_s = 1.0 / self.config.frame_rate_hz
        last_stamp_s = -math.inf
        while True:
            snap: Snapshot | None = snapshot()
            if snap is None or snap.state.time_s < last_stamp_s + period_s:
                await asyncio.sleep(0.005)
                continue
            stamp_s = snap.state.time_s
            try:
                image = await asyncio.to_thread(self._render, snap)
                await self._stream.publish(stamp_s, image)
                self.frames_published += 1
            except asyncio.CancelledError:
                raise
            except Exception:
                self.render_errors += 1
                if self.render_errors <= 3:
                    log.exception("rendering a camera frame failed")
                with contextlib.suppress(Exception):
                    await asyncio.sleep(0.1)
            last_stamp_s = stamp_s
