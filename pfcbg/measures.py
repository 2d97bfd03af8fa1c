"""Image measures of a detected target (spec: tasks.md, "Frames and units").

Pixel coordinates follow OpenCV: x right, y down, origin at the top-left
corner of the top-left pixel, so a box spanning the whole image is
(0, 0, I_w, I_h). The vision pipeline and the geometric ground truth both
produce these values; the state classifiers and rewards consume them.
"""

import math
from dataclasses import dataclass

from pfcbg.errors import MeasureError

CUT_MARGIN_PX = 2.0  # a side is cut when the outline is within this of the border


@dataclass(frozen=True, slots=True)
class BoundingBox:
    x_min_px: float
    y_min_px: float
    x_max_px: float
    y_max_px: float


@dataclass(frozen=True, slots=True)
class CutSides:
    left: bool
    top: bool
    right: bool
    bottom: bool

    @property
    def any(self) -> bool:
        return self.left or self.top or self.right or self.bottom


@dataclass(frozen=True, slots=True)
class ImageMeasures:
    """The visible bounding box of the target, or ``bbox=None`` when none was found."""

    image_w_px: int
    image_h_px: int
    bbox: BoundingBox | None
    cut_margin_px: float = CUT_MARGIN_PX

    def __post_init__(self) -> None:
        if self.image_w_px <= 0 or self.image_h_px <= 0:
            raise MeasureError(
                f"image size must be positive, got {self.image_w_px}x{self.image_h_px}"
            )
        b = self.bbox
        if b is None:
            return
        values = (b.x_min_px, b.y_min_px, b.x_max_px, b.y_max_px)
        if not all(math.isfinite(v) for v in values):
            raise MeasureError(f"bounding box must be finite, got {b}")
        if not (0.0 <= b.x_min_px <= b.x_max_px <= self.image_w_px):
            raise MeasureError(f"bounding box x range outside the image: {b}")
        if not (0.0 <= b.y_min_px <= b.y_max_px <= self.image_h_px):
            raise MeasureError(f"bounding box y range outside the image: {b}")

    @property
    def found(self) -> bool:
        return self.bbox is not None

    def _box(self) -> BoundingBox:
        if self.bbox is None:
            raise MeasureError("no target found: the measure is undefined")
        return self.bbox

    @property
    def w_px(self) -> float:
        b = self._box()
        return b.x_max_px - b.x_min_px

    @property
    def h_px(self) -> float:
        b = self._box()
        return b.y_max_px - b.y_min_px

    @property
    def g_left_px(self) -> float:
        return self._box().x_min_px

    @property
    def g_right_px(self) -> float:
        return self.image_w_px - self._box().x_max_px

    @property
    def g_up_px(self) -> float:
        return self._box().y_min_px

    @property
    def g_down_px(self) -> float:
        return self.image_h_px - self._box().y_max_px

    @property
    def e_x(self) -> float:
        """Horizontal offset of the box centre, in image widths; negative left."""
        b = self._box()
        return ((b.x_min_px + b.x_max_px) / 2 - self.image_w_px / 2) / self.image_w_px

    @property
    def e_y(self) -> float:
        """Vertical offset of the box centre, in image heights; negative up."""
        b = self._box()
        return ((b.y_min_px + b.y_max_px) / 2 - self.image_h_px / 2) / self.image_h_px

    @property
    def cut(self) -> CutSides:
        """Which image borders cut the target (outline within ``cut_margin_px`` of them).

        A target cut on two opposite sides counts as not cut on that axis (spec).
        """
        if self.bbox is None:
            return CutSides(False, False, False, False)
        m = self.cut_margin_px
        left = self.g_left_px <= m
        right = self.g_right_px <= m
        top = self.g_up_px <= m
        bottom = self.g_down_px <= m
        if left and right:
            left = right = False
        if top and bottom:
            top = bottom = False
        return CutSides(left=left, top=top, right=right, bottom=bottom)


@dataclass(frozen=True, slots=True)
class ObstacleMeasures:
    """The nearest obstacle's blob from stereo depth, and the flight corridor it is judged in.

    ``corridor_x_min_px``/``corridor_x_max_px`` bound the image band that the
    vehicle's width sweeps at the obstacle's depth: I_w/2 -+ f_x * half_width / depth.
    """

    image: ImageMeasures
    depth_m: float | None  # the blob's (median) depth; None when no obstacle
    corridor_x_min_px: float | None
    corridor_x_max_px: float | None

    @property
    def found(self) -> bool:
        return self.image.found


def corridor_band_px(
    image_w_px: int, fx_px: float, depth_m: float, half_width_m: float = 0.5
) -> tuple[float, float]:
    """The image band (x_min, x_max) swept by a vehicle of half width ``half_width_m`` at ``depth_m``."""
    if not (math.isfinite(depth_m) and depth_m > 0.0):
        raise MeasureError(f"depth must be positive and finite, got {depth_m}")
    half_px = fx_px * half_width_m / depth_m
    centre = image_w_px / 2
    return centre - half_px, centre + half_px
