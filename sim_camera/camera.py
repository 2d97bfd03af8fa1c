"""A pinhole camera (optional radial distortion) on a body mount, and a rectified stereo rig.

Pixel coordinates returned by :meth:`PinholeCamera.project` follow
``cv2.projectPoints``: pixel centres at integers, so pixel (i, j) covers
[i - 0.5, i + 0.5] x [j - 0.5, j + 0.5]. The image measures of
``pfcbg.measures`` use pixel EDGES (a box over the whole image is
(0, 0, I_w, I_h)): edge coordinate = OpenCV coordinate + 0.5. The default
principal point is the image centre, (W - 1) / 2 and (H - 1) / 2 in OpenCV
coordinates (W / 2, H / 2 in edge coordinates).

Mount: the camera sits at ``mount_pos_frd_m`` in the body frame and is turned
from "looking along body forward" by ``mount_euler_rad`` (roll/pitch/yaw of the
camera's forward axis relative to the body, 3-2-1). With the default mount the
camera x axis is body right, y body down and z body forward.
"""

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import NamedTuple, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from foundation.frames import Euler, Frd, Ned, rotation_ned_from_frd
from foundation.numbers import is_finite
from sim_camera.errors import CameraError
from sim_camera.geometry import CAM_TO_FRD


def _finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise CameraError(f"{name}: must be a number, got {value!r}") from exc
    if not is_finite(v):
        raise CameraError(f"{name}: must be finite, got {v}")
    return v


def as_ned(pos_ned_m: Iterable[float]) -> Ned:
    """Validate a position (any 3-sequence, metres, NED) and return it as ``Ned``."""
    try:
        n, e, d = (float(x) for x in pos_ned_m)
    except (TypeError, ValueError) as exc:
        raise CameraError(f"pos_ned_m: must be three numbers, got {pos_ned_m!r}") from exc
    if not all(math.isfinite(x) for x in (n, e, d)):
        raise CameraError(f"pos_ned_m: must be finite, got {pos_ned_m!r}")
    return Ned(n, e, d)


def as_euler(euler_rad: Iterable[float]) -> Euler:
    """Validate Euler angles (roll, pitch, yaw; radians) and return them as ``Euler``."""
    try:
        r, p, y = (float(x) for x in euler_rad)
    except (TypeError, ValueError) as exc:
        raise CameraError(f"euler_rad: must be three numbers, got {euler_rad!r}") from exc
    if not all(math.isfinite(x) for x in (r, p, y)):
        raise CameraError(f"euler_rad: must be finite, got {euler_rad!r}")
    return Euler(r, p, y)


@dataclass(frozen=True)
class CameraPose:
    """Where one camera is: X_cam = r_cw @ X_ned + t_cw; ``centre_ned_m`` is the optical centre."""

    r_cw: NDArray[np.float64]  # (3, 3) world NED -> camera
    t_cw: NDArray[np.float64]  # (3,)
    centre_ned_m: NDArray[np.float64]  # (3,)

    def to_camera(self, points_ned_m: NDArray[np.float64]) -> NDArray[np.float64]:
        points_cam: NDArray[np.float64] = points_ned_m @ self.r_cw.T + self.t_cw
        return points_cam


class Intrinsics(NamedTuple):
    """A camera's resolved pinhole intrinsics (OpenCV convention, pixels)."""

    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float


_MOUNT_AT_ORIGIN = Frd(0.0, 0.0, 0.0)
_MOUNT_FORWARD = Euler(0.0, 0.0, 0.0)


@dataclass(frozen=True)
class PinholeCamera:
    width_px: int = 640
    height_px: int = 480
    hfov_deg: float = 60.0  # used only when fx_px is not given
    fx_px: float | None = None
    fy_px: float | None = None  # defaults to fx_px (square pixels)
    cx_px: float | None = None  # OpenCV convention; defaults to (width_px - 1) / 2
    cy_px: float | None = None
    k1: float = 0.0  # radial distortion, OpenCV model: x_d = x (1 + k1 r^2 + k2 r^4)
    k2: float = 0.0
    mount_pos_frd_m: Frd = _MOUNT_AT_ORIGIN
    mount_euler_rad: Euler = _MOUNT_FORWARD
    near_m: float = 0.05  # near clipping plane (camera z)
    _r_frd_cam: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    # fx_px..cy_px as floats: the fields say None for "derive", typed code reads these
    _intrinsics: Intrinsics = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("width_px", "height_px"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v <= 0:
                raise CameraError(f"{name}: must be a positive integer, got {v!r}")
        hfov = _finite("hfov_deg", self.hfov_deg)
        if self.fx_px is None:
            if not 0.0 < hfov < 179.0:
                raise CameraError(f"hfov_deg: must be in (0, 179), got {hfov}")
            fx = (self.width_px / 2.0) / math.tan(math.radians(hfov) / 2.0)
        else:
            fx = _finite("fx_px", self.fx_px)
        fy = fx if self.fy_px is None else _finite("fy_px", self.fy_px)
        if fx <= 0.0 or fy <= 0.0:
            raise CameraError(f"fx_px, fy_px: must be positive, got {fx}, {fy}")
        cx = (self.width_px - 1) / 2.0 if self.cx_px is None else _finite("cx_px", self.cx_px)
        cy = (self.height_px - 1) / 2.0 if self.cy_px is None else _finite("cy_px", self.cy_px)
        object.__setattr__(self, "fx_px", fx)
        object.__setattr__(self, "fy_px", fy)
        object.__setattr__(self, "cx_px", cx)
        object.__setattr__(self, "cy_px", cy)
        object.__setattr__(self, "_intrinsics", Intrinsics(fx, fy, cx, cy))
        object.__setattr__(self, "hfov_deg", math.degrees(2.0 * math.atan(self.width_px / 2 / fx)))
        object.__setattr__(self, "k1", _finite("k1", self.k1))
        object.__setattr__(self, "k2", _finite("k2", self.k2))
        near = _finite("near_m", self.near_m)
        if near <= 0.0:
            raise CameraError(f"near_m: must be positive, got {near}")
        try:
            mount_pos = Frd(*(_finite("mount_pos_frd_m", v) for v in self.mount_pos_frd_m))
            mount_eul = Euler(*(_finite("mount_euler_rad", v) for v in self.mount_euler_rad))
        except TypeError as exc:
            raise CameraError(f"mount: must be three numbers each: {exc}") from exc
        object.__setattr__(self, "mount_pos_frd_m", mount_pos)
        object.__setattr__(self, "mount_euler_rad", mount_eul)
        r_frd_cam = np.array(rotation_ned_from_frd(mount_eul)) @ CAM_TO_FRD
        object.__setattr__(self, "_r_frd_cam", r_frd_cam)

    @property
    def K(self) -> NDArray[np.float64]:
        return np.array(
            [[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]]
        )

    @property
    def intrinsics(self) -> Intrinsics:
        """fx_px, fy_px, cx_px, cy_px as resolved at construction (never None)."""
        return self._intrinsics

    @property
    def dist_coeffs(self) -> NDArray[np.float64]:
        """OpenCV order (k1, k2, p1, p2, k3)."""
        return np.array([self.k1, self.k2, 0.0, 0.0, 0.0])

    @property
    def distorted(self) -> bool:
        return self.k1 != 0.0 or self.k2 != 0.0

    @property
    def size_px(self) -> tuple[int, int]:
        return self.width_px, self.height_px

    def pose(self, pos_ned_m: Iterable[float], euler_rad: Iterable[float]) -> CameraPose:
        """The camera's pose for a vehicle at ``pos_ned_m`` with attitude ``euler_rad``."""
        pos = np.asarray(as_ned(pos_ned_m), dtype=float)
        r_nb = np.array(rotation_ned_from_frd(as_euler(euler_rad)))
        r_wc = r_nb @ self._r_frd_cam  # camera -> world
        centre = pos + r_nb @ np.asarray(self.mount_pos_frd_m, dtype=float)
        r_cw = r_wc.T
        return CameraPose(r_cw=r_cw, t_cw=-r_cw @ centre, centre_ned_m=centre)

    def distort_normalised(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        """Apply the radial model to normalised image coordinates (N, 2)."""
        if not self.distorted:
            return xy
        r2 = np.sum(xy * xy, axis=-1, keepdims=True)
        distorted: NDArray[np.float64] = xy * (1.0 + self.k1 * r2 + self.k2 * r2 * r2)
        return distorted

    def project_camera(self, points_cam: ArrayLike) -> NDArray[np.float64]:
        """Project camera-frame points (N, 3) to OpenCV pixels (N, 2); NaN where z <= 0."""
        p = np.asarray(points_cam, dtype=float).reshape(-1, 3)
        z = p[:, 2:3]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = np.where(z > 0.0, p[:, :2] / z, np.nan)
        xy = self.distort_normalised(xy)
        fx, fy, cx, cy = self.intrinsics
        return np.column_stack((fx * xy[:, 0] + cx, fy * xy[:, 1] + cy))

    def project(
        self, points_ned_m: ArrayLike, pos_ned_m: Iterable[float], euler_rad: Iterable[float]
    ) -> NDArray[np.float64]:
        """Project world points (N, 3), NED metres, to OpenCV pixels (N, 2); NaN behind the camera."""
        pts = np.asarray(points_ned_m, dtype=float).reshape(-1, 3)
        return self.project_camera(self.pose(pos_ned_m, euler_rad).to_camera(pts))

    def rvec_tvec(
        self, pos_ned_m: Iterable[float], euler_rad: Iterable[float]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The pose as OpenCV's (rvec, tvec) for ``cv2.projectPoints`` of NED points."""
        import cv2

        pose = self.pose(pos_ned_m, euler_rad)
        rvec, _ = cv2.Rodrigues(pose.r_cw)
        # Rodrigues keeps the input's float64; OpenCV's stubs say "some numeric array"
        return cast("NDArray[np.float64]", rvec.reshape(3)), pose.t_cw.copy()

    def with_mount_offset(self, offset_cam_m: ArrayLike) -> "PinholeCamera":
        """The same camera moved by ``offset_cam_m`` along its own axes (x right, y down, z fwd)."""
        shift_frd = self._r_frd_cam @ np.asarray(offset_cam_m, dtype=float)
        mount = np.asarray(self.mount_pos_frd_m, dtype=float) + shift_frd
        return PinholeCamera(
            width_px=self.width_px,
            height_px=self.height_px,
            fx_px=self.fx_px,
            fy_px=self.fy_px,
            cx_px=self.cx_px,
            cy_px=self.cy_px,
            k1=self.k1,
            k2=self.k2,
            mount_pos_frd_m=Frd(*(float(v) for v in mount)),
            mount_euler_rad=self.mount_euler_rad,
            near_m=self.near_m,
        )


@dataclass(frozen=True)
class StereoRig:
    """A rectified stereo pair: the LEFT camera is ``camera`` itself (at its mount, by default
    the body origin); the RIGHT camera is the same camera moved ``baseline_m`` along the
    camera x axis (body right). Both share K and orientation, so a point at depth Z has
    disparity x_left - x_right = fx * B / Z, and depth from the left image is depth from
    the mount point. (With radial distortion both images are distorted alike and are no
    longer rectified: use an undistorted camera for stereo.)"""

    camera: PinholeCamera = PinholeCamera()
    baseline_m: float = 0.15
    right: PinholeCamera = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.camera, PinholeCamera):
            raise CameraError(f"camera: must be a PinholeCamera, got {type(self.camera).__name__}")
        b = _finite("baseline_m", self.baseline_m)
        if b <= 0.0:
            raise CameraError(f"baseline_m: must be positive, got {b}")
        object.__setattr__(self, "baseline_m", b)
        object.__setattr__(self, "right", self.camera.with_mount_offset(np.array([b, 0.0, 0.0])))

    @property
    def left(self) -> PinholeCamera:
        return self.camera

    @property
    def fx_px(self) -> float:
        return self.camera.intrinsics.fx_px

    def disparity_px(self, depth_m: float) -> float:
        return self.fx_px * self.baseline_m / depth_m

    def depth_m(self, disparity_px: float) -> float:
        return self.fx_px * self.baseline_m / disparity_px
