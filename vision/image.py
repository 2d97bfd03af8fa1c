"""Checks on the images handed to the pipelines: the one place bad input is refused."""

from typing import cast

import numpy as np
from cv2.typing import MatLike
from numpy.typing import NDArray

from vision.errors import VisionError


def check_bgr(image_bgr: object, name: str = "image_bgr") -> NDArray[np.uint8]:
    """Return ``image_bgr`` if it is an H x W x 3 uint8 array (OpenCV's BGR order), else raise."""
    if not isinstance(image_bgr, np.ndarray):
        raise VisionError(f"{name} must be a numpy array, got {type(image_bgr).__name__}")
    if image_bgr.dtype != np.uint8:
        raise VisionError(f"{name} must be uint8 (8-bit BGR), got dtype {image_bgr.dtype}")
    if image_bgr.ndim != 3 or image_bgr.shape[2] != 3:
        raise VisionError(f"{name} must be H x W x 3 (BGR), got shape {image_bgr.shape}")
    if image_bgr.shape[0] < 2 or image_bgr.shape[1] < 2:
        raise VisionError(f"{name} is too small: {image_bgr.shape[1]}x{image_bgr.shape[0]} px")
    return cast("NDArray[np.uint8]", image_bgr)  # the dtype was checked above


def as_uint8(mat: MatLike) -> NDArray[np.uint8]:
    """An OpenCV result that is 8-bit by what made it (a threshold; a resize, morphology or
    colour conversion of an 8-bit image; a decoded or captured colour frame): OpenCV's
    stubs type every result as any numeric array."""
    return cast("NDArray[np.uint8]", mat)
