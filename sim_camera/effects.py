"""Optional sensor degradations of a rendered image: exposure, blur, noise."""

import math
from dataclasses import dataclass
from typing import cast

import cv2
import numpy as np
from numpy.typing import NDArray

from sim_camera.errors import CameraError


@dataclass(frozen=True)
class SensorEffects:
    """Optional image degradations, applied in this order: exposure, blur, noise."""

    noise_sigma: float = 0.0  # Gaussian noise, grey levels (0..255 scale)
    blur_sigma_px: float = 0.0  # Gaussian blur
    exposure_gain: float = 1.0  # multiplies the image before saturation
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("noise_sigma", "blur_sigma_px", "exposure_gain"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise CameraError(f"{name}: must be a finite number, got {v!r}")
            if v < 0.0:
                raise CameraError(f"{name}: must not be negative, got {v}")


def apply_effects(img: NDArray[np.uint8], fx: SensorEffects, noise_index: int) -> NDArray[np.uint8]:
    """``img`` degraded by ``fx`` (a new array); ``noise_index`` numbers the noisy frames of
    one renderer, so that each gets its own draw from ``default_rng([fx.seed, noise_index])``."""
    # casts: OpenCV's stubs type every result as "some numeric array"; convertScaleAbs
    # makes uint8 and GaussianBlur keeps the dtype
    out = img
    if fx.exposure_gain != 1.0:
        out = cast("NDArray[np.uint8]", cv2.convertScaleAbs(out, alpha=fx.exposure_gain))
    if fx.blur_sigma_px > 0.0:
        out = cast("NDArray[np.uint8]", cv2.GaussianBlur(out, (0, 0), fx.blur_sigma_px))
    if fx.noise_sigma > 0.0:
        rng = np.random.default_rng([fx.seed, noise_index])
        noise = rng.normal(0.0, fx.noise_sigma, size=out.shape).astype(np.float32)
        noisy = cv2.add(out.astype(np.float32), noise)
        out = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)

    return out if out is not img else img.copy()
