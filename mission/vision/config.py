"""Frozen parameters of the three vision pipelines, with their documented defaults.

Hue, saturation and value follow OpenCV's 8-bit HSV: H in [0, 180) (degrees / 2),
S and V in [0, 255]. All sizes are in pixels of the full-resolution image unless
the name says otherwise. docs/vision.md explains each default.
"""

from dataclasses import dataclass, field

from mission.errors import VisionError


@dataclass(frozen=True, slots=True)
class HsvRange:
    """An inclusive HSV box; ``hue_min > hue_max`` wraps through 0 (for reds)."""

    hue_min: int
    hue_max: int
    sat_min: int = 0
    sat_max: int = 255
    val_min: int = 0
    val_max: int = 255

    def __post_init__(self) -> None:
        for name in ("hue_min", "hue_max"):
            v = getattr(self, name)
            if not (0 <= v < 180):
                raise VisionError(f"HsvRange.{name} must be in [0, 180), got {v}")
        for name in ("sat_min", "sat_max", "val_min", "val_max"):
            v = getattr(self, name)
            if not (0 <= v <= 255):
                raise VisionError(f"HsvRange.{name} must be in [0, 255], got {v}")
        if self.sat_min > self.sat_max or self.val_min > self.val_max:
            raise VisionError(f"HsvRange saturation/value minimum above maximum: {self}")


def _positive(owner: str, **values: float) -> None:
    for name, v in values.items():
        if not v > 0:
            raise VisionError(f"{owner}.{name} must be positive, got {v}")


def _fraction(owner: str, **values: float) -> None:
    for name, v in values.items():
        if not (0.0 <= v <= 1.0):
            raise VisionError(f"{owner}.{name} must be in [0, 1], got {v}")


@dataclass(frozen=True, slots=True)
class FrameTargetConfig:
    """A coloured frame (the window's or the door's) found by colour, blocks and Hough edges.

    Stages: HSV threshold -> erode + dilate (``morph_kernel_px``) -> ``block_px``
    blocks whose colour fraction is at least ``block_fill_min`` form the coarse
    image; its connected regions are the candidates -> at full resolution each
    candidate's outer outline, its straight edges by probabilistic Hough
    (``hough_*``), refined by a least-squares fit of the outline points within
    ``refine_band_px`` of each Hough segment -> the target is the largest
    frame-like candidate (colour fraction of its convex hull at most
    ``frame_fill_max``: a frame is hollow, a solid object of the same colour is
    not); when no candidate is frame-like, the largest one with a straight edge.
    """

    colour: HsvRange
    block_px: int = 20
    block_fill_min: float = 0.05
    morph_kernel_px: int = 3
    min_area_px: int = 60
    frame_fill_max: float = 0.75
    hough_rho_px: float = 1.0
    hough_theta_deg: float = 1.0
    hough_votes_min: int = 20
    hough_length_min_px: int = 20
    hough_gap_max_px: int = 4
    refine_band_px: float = 2.0
    border_band_px: float = 1.5
    max_candidates: int = 4

    def __post_init__(self) -> None:
        owner = type(self).__name__
        _positive(
            owner,
            block_px=self.block_px,
            morph_kernel_px=self.morph_kernel_px,
            min_area_px=self.min_area_px,
            hough_rho_px=self.hough_rho_px,
            hough_theta_deg=self.hough_theta_deg,
            hough_votes_min=self.hough_votes_min,
            hough_length_min_px=self.hough_length_min_px,
            refine_band_px=self.refine_band_px,
            border_band_px=self.border_band_px,
            max_candidates=self.max_candidates,
        )
        _fraction(owner, block_fill_min=self.block_fill_min, frame_fill_max=self.frame_fill_max)
        if self.hough_gap_max_px < 0:
            raise VisionError(f"{owner}.hough_gap_max_px must be >= 0, got {self.hough_gap_max_px}")


# The window's frame is green (paper, Fig. 6a). Saturation >= 90 keeps grey walls,
# floors and sky out; value >= 40 keeps the frame in shade.
WINDOW_GREEN = HsvRange(hue_min=40, hue_max=85, sat_min=90, val_min=40)


@dataclass(frozen=True, slots=True)
class WindowConfig:
    target: FrameTargetConfig = field(default_factory=lambda: FrameTargetConfig(WINDOW_GREEN))
    tau: float = 0.06  # goal tolerance on e_x, e_y (spec)
    cut_margin_px: float = 2.0  # a side is cut within this of the border (spec)


# The door's frame colour (a distinct orange-red).
DOOR_COLOUR = HsvRange(hue_min=170, hue_max=15, sat_min=120, val_min=50)


@dataclass(frozen=True, slots=True)
class DoorConfig:
    target: FrameTargetConfig = field(default_factory=lambda: FrameTargetConfig(DOOR_COLOUR))
    tau: float = 0.06
    cut_margin_px: float = 2.0
