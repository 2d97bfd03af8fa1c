"""SitlConfig and SitlPorts: what one SITL vehicle is started with."""

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from aircraft.sitl.camera_component import CameraConfig
from aircraft.sitl.errors import SitlConfigError
from aircraft.sitl.geo import DEFAULT_HOME, GeoPoint
from aircraft.sitl.runner import check_speed_factor
from aircraft.sitl.scene_camera import SceneCameraConfig


@dataclass(frozen=True, slots=True)
class SitlPorts:
    """UDP ports. PX4 SITL instance N: API 14580+N -> 14540+N, GCS 18570+N -> 14550+N."""

    api_bind: int
    api_remote: int
    gcs_bind: int
    gcs_remote: int

    @classmethod
    def for_instance(cls, instance: int) -> "SitlPorts":
        return cls(14580 + instance, 14540 + instance, 18570 + instance, 14550 + instance)


@dataclass(frozen=True, slots=True)
class SitlConfig:
    instance: int = 0  # offsets the ports and the system id (1 + instance)
    ports: SitlPorts | None = None  # None: SitlPorts.for_instance(instance)
    bind_host: str = "127.0.0.1"
    remote_host: str = "127.0.0.1"
    home: GeoPoint = DEFAULT_HOME
    seed: int = 0
    speed_factor: float = 1.0  # simulated seconds per wall second
    log_dir: Path | None = None  # a .tlog of every packet in and out goes here
    scene_path: Path | None = None  # a sim_camera scene: rendered camera stream + collisions
    scene_camera: SceneCameraConfig | None = None  # how to render it (None: defaults)
    camera: CameraConfig | None = None  # camera component; None: only with a scene
    wind: Any = None  # aircraft.simulator.Wind or None
    sim_config: Any = None  # aircraft.simulator.SimConfig or None (defaults)
    chunk_s: float = 0.02  # simulated time per physics chunk (a multiple of 1/physics_hz)
    rates_hz: dict[int, float] | None = None  # stream rates per message id (None: defaults)
    param_overrides: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not 0 <= self.instance <= 200:
            raise SitlConfigError(f"instance must be in [0, 200], got {self.instance}")
        check_speed_factor(self.speed_factor)
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise SitlConfigError(f"seed must be a non-negative int, got {self.seed!r}")

    @property
    def sys_id(self) -> int:
        return 1 + self.instance

    @property
    def resolved_ports(self) -> SitlPorts:
        return self.ports if self.ports is not None else SitlPorts.for_instance(self.instance)
