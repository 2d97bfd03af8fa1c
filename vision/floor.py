"""The floor as a plane in disparity space, found by RANSAC from the image alone.

For a rectified pair and a flat floor, 1 / depth is affine in the pixel
coordinates, so the floor's disparity is d(x, y) = a x + b y + c. A level
camera at height h sees b = B / h (per full-resolution row) and a = 0; roll
tilts it (a / b = -tan(roll)). No altitude or attitude is needed.
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True, slots=True)
class FloorPlane:
    """Disparity of the floor at pixel (x, y), in the units and pixels it was fitted in."""

    a: float
    b: float
    c: float
    inlier_fraction: float

    def disparity(self, x: NDArray[np.floating], y: NDArray[np.floating]) -> NDArray[np.floating]:
        out: NDArray[np.floating] = self.a * x + self.b * y + self.c
        return out


def fit_floor(
    x: NDArray[np.floating],
    y: NDArray[np.floating],
    d: NDArray[np.floating],
    band: float,
    iterations: int,
    inliers_min: float,
    tilt_max: float,
    slope_min: float,
    rng: np.random.Generator,
    horizon: tuple[float, float, float] | None = None,
) -> FloorPlane | None:
    """RANSAC plane d = a x + b y + c over samples (x, y, d); None when no floor-like plane fits.

    Floor-like: b >= slope_min > 0 (nearer, so larger disparity, lower in the
    image; a level camera at height h has b = B / h, so slope_min = B / h_max
    bounds the camera height) and |a| <= tilt_max * b; with ``horizon`` (x, y_min, y_max)
    also the plane's horizon, the row where its disparity is 0, at column x within
    [y_min, y_max] (a floor's horizon is the principal row, moved by the camera's pitch).
    Returns the least-squares refit on the best inliers.
    """
    n = len(d)
    if n < 3:
        return None
    idx = rng.integers(0, n, size=(iterations, 3))
    px, py, pd = x[idx], y[idx], d[idx]  # iterations x 3
    # solve each 3 x 3 system [x y 1] [a b c]^T = d
    mats = np.stack([px, py, np.ones_like(px)], axis=-1)
    det = np.linalg.det(mats)
    ok = np.abs(det) > 1e-6
    if not np.any(ok):
        return None
    coef = np.linalg.solve(mats[ok], pd[ok][..., None])[..., 0]  # k x 3
    a, b = coef[:, 0], coef[:, 1]
    floorlike = (b >= slope_min) & (np.abs(a) <= tilt_max * b)
    if horizon is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            row = -(a * horizon[0] + coef[:, 2]) / b
        floorlike &= (row >= horizon[1]) & (row <= horizon[2])
    if not np.any(floorlike):
        return None
    coef = coef[floorlike]
    # k x n residuals as one (k x 3) @ (3 x n) product
    resid = np.abs(coef @ np.stack([x, y, np.ones_like(x)]) - d)
    counts = np.count_nonzero(resid <= band, axis=1)
    best = int(np.argmax(counts))
    if counts[best] < inliers_min * n:
        return None
    inl = resid[best] <= band
    A = np.stack([x[inl], y[inl], np.ones(int(counts[best]))], axis=1)
    (a1, b1, c1), *_ = np.linalg.lstsq(A, d[inl], rcond=None)
    refit_ok = b1 >= slope_min and abs(a1) <= tilt_max * b1
    if refit_ok and horizon is not None:
        refit_ok = horizon[1] <= -(a1 * horizon[0] + c1) / b1 <= horizon[2]
    if not refit_ok:
        a1, b1, c1 = coef[best]
    return FloorPlane(float(a1), float(b1), float(c1), float(counts[best]) / n)
