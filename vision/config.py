"""Frozen parameters of the three vision pipelines, with their documented defaults.

Hue, saturation and value follow OpenCV's 8-bit HSV: H in [0, 180) (degrees / 2),
S and V in [0, 255]. All sizes are in pixels of the full-resolution image unless
the name says otherwise. docs/vision.md explains each default.
"""

import math
from dataclasses import dataclass, field

from pfcbg.states import TAU
from vision.errors import VisionError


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
    not). A solid candidate can only be the remnant of a frame cut by the image
    border: bars (mean thickness 2 area / perimeter at most ``bar_width_max_px``,
    about 1.6 times the window's 0.15 m bar at the 3.5 m standoff) touching the
    border, either thin across their box (at most ``bar_width_max_px``, or at
    least ``bar_elongation_min`` times longer than wide) or L-shaped corners
    (hull fill at most ``corner_fill_max``); any other
    solid candidate is discarded. Among solid bars the largest with a straight
    edge wins. With ``merge_bars`` a solid
    winner is united with the other solid candidates beside it (rows overlapping by
    ``bar_overlap_min`` of the shorter): the two jambs of a door cut at the top.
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
    hough_downscale: int = 4
    refine_band_px: float = 2.0
    refine_stride: int = 4
    max_edges: int = 8
    border_band_px: float = 1.5
    max_candidates: int = 4
    bar_width_max_px: float = 40.0
    corner_fill_max: float = 0.9
    bar_elongation_min: float = 3.0
    merge_bars: bool = False  # the door: join its two jambs when the lintel is out of view
    bar_overlap_min: float = 0.7
    # the sizes above are for an image this wide; others are scaled to the image's width
    reference_width_px: int = 640
    # the search runs on the image averaged down to no less than this width (docs/vision.md)
    search_width_min_px: int = 320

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
            hough_downscale=self.hough_downscale,
            refine_band_px=self.refine_band_px,
            refine_stride=self.refine_stride,
            max_edges=self.max_edges,
            reference_width_px=self.reference_width_px,
            search_width_min_px=self.search_width_min_px,
            border_band_px=self.border_band_px,
            max_candidates=self.max_candidates,
            bar_width_max_px=self.bar_width_max_px,
            bar_elongation_min=self.bar_elongation_min,
        )
        _fraction(
            owner,
            block_fill_min=self.block_fill_min,
            frame_fill_max=self.frame_fill_max,
            bar_overlap_min=self.bar_overlap_min,
            corner_fill_max=self.corner_fill_max,
        )
        if self.hough_gap_max_px < 0:
            raise VisionError(f"{owner}.hough_gap_max_px must be >= 0, got {self.hough_gap_max_px}")


# The window's frame is green (paper, Fig. 6a). Saturation >= 90 keeps grey walls,
# floors and sky out; value >= 20 keeps the frame in shade (a frame lit by the ambient light
# alone, in a vignetted corner of an analog camera, reads V 23 and up: docs/vision.md).
WINDOW_GREEN = HsvRange(hue_min=40, hue_max=85, sat_min=90, val_min=20)


@dataclass(frozen=True, slots=True)
class WindowConfig:
    target: FrameTargetConfig = field(default_factory=lambda: FrameTargetConfig(WINDOW_GREEN))
    tau: float = TAU  # goal tolerance on e_x, e_y (spec)
    cut_margin_px: float = 2.0  # a side is cut within this of the border (spec)


# The door's frame colour: magenta (BGR 200, 40, 200 in the default scene), hue ~150.
DOOR_COLOUR = HsvRange(hue_min=135, hue_max=165, sat_min=90, val_min=20)


@dataclass(frozen=True, slots=True)
class DoorConfig:
    target: FrameTargetConfig = field(
        default_factory=lambda: FrameTargetConfig(DOOR_COLOUR, merge_bars=True)
    )
    tau: float = TAU  # goal tolerance on e_x, e_y (spec)
    cut_margin_px: float = 2.0


@dataclass(frozen=True, slots=True)
class StereoCalibration:
    """A rectified stereo pair's geometry: the left camera's focal length and the baseline.

    Rectified means both images share fx, the principal point and the rows, and
    the right camera sits ``baseline_m`` to the right (+x) of the left one; depth
    along the left camera's z is fx * B / disparity.
    """

    fx_px: float
    baseline_m: float

    def __post_init__(self) -> None:
        _positive(type(self).__name__, fx_px=self.fx_px, baseline_m=self.baseline_m)


@dataclass(frozen=True, slots=True)
class ObstacleConfig:
    """Binocular obstacle detection: StereoSGBM on a downscaled pair, near mask, largest blob.

    Disparities are computed at 1 / ``downscale`` resolution (the search spans
    ``num_disparities`` px there, so full-resolution disparities up to
    ``downscale * num_disparities`` px: nearer than fx * B / that is out of range).
    Pixels nearer than ``depth_max_m`` form the near mask. The floor is nearer too,
    so it is removed first: a plane d = a x + b y + c fitted by RANSAC to the
    disparities of the image's lower ``floor_rows_fraction`` (a flat floor is a
    plane in (x, y, disparity)); pixels within ``floor_band_px`` of its disparity
    are floor. Its slope b must be at least B / ``depth_max_m`` (a level camera at
    height h sees b = B / h; from higher than ``depth_max_m`` the floor has no near
    pixel at all). Disparities where the downscaled left image has no texture (mean
    |Sobel x| over ``texture_window_px`` under ``texture_min`` grey levels) are
    dropped: semi-global matching fills uniform sky with the disparity of the
    nearest edge, which would make the whole sky "near". The fit counts as a floor only when the disparity grows downwards
    (b > 0) and its tilt |a / b| is under tan(``floor_roll_max_deg``).
    """

    depth_max_m: float = 6.0
    downscale: int = 2
    num_disparities: int = 16
    block_px: int = 5
    uniqueness_ratio: int = 10
    texture_min: float = 10.0
    texture_window_px: int = 5
    speckle_window_px: int = 40
    speckle_range_px: int = 2
    floor_rejection: bool = True
    floor_rows_fraction: float = 0.5
    floor_band_px: float = 1.0
    floor_iterations: int = 48
    floor_inliers_min: float = 0.15
    floor_roll_max_deg: float = 25.0
    # the plane's horizon (its disparity 0) at the centre column is at most this far from
    # the principal row: the hovering camera pitches 4 deg at most (see evidence_rows_fraction)
    floor_horizon_max_deg: float = 10.0
    floor_seed: int = 0
    blob_min_px: int = 300
    # the near mask is opened by a rectangle this many rows of the downscaled grid tall
    # (and 3 columns wide): a horizontal streak shorter than that is no obstacle (its
    # disparity is a repeated texture's alias: a checkered floor at the horizon); twice
    # the SGBM block's height, doubled, and odd (the opening's anchor is its centre)
    blob_rows_min: int = 11
    edge_refine_px: int = 10
    foot_reach_px: int = 40  # the bottom edge is searched this far above and below the blob's
    # the obstacle's depth (the corridor's) is its nearest: this percentile of the blob's
    # disparities (a high one, not the maximum: a few pixels of a disparity map are wrong)
    near_disparity_percentile: float = 85.0
    vehicle_half_width_m: float = 0.5  # the spec's 1.0 m collision box
    # rows too high to hold anything in the vehicle's path are not matched (matched_top_px):
    # the box's top above the camera (the spec's 0.35 m tall box) and the camera's pitch
    # down at most (the hovering camera's, as evidence_rows_fraction assumes)
    vehicle_half_height_m: float = 0.175
    match_pitch_max_deg: float = 4.0
    # pieces of one object: near components whose mean disparity is within this share of
    # the largest's and whose rows overlap it are merged with it, when the gap between them
    # is under what an object ``merge_width_max_m`` wide spans at that disparity (a pole
    # whose face has no texture shows only its two outline edges, two components; their
    # disparities differ by up to about 13 % under the analog-video profile: the
    # development family coarse-noise, docs/vision.md)
    merge_disparity_share: float = 0.15
    merge_width_max_m: float = 1.2
    # the safety rule (docs/vision.md): never CLEAR while near evidence stands in the corridor.
    # A column of the downscaled near mask with at least ``evidence_rows_min`` pixels inside
    # the corridor at their own disparity is evidence; the corridor is grown by
    # ``evidence_margin_m`` on each side (disparities blur at a depth step: a pole's corner
    # reads up to about 13 % far) and ``evidence_margin_px``.
    evidence_rows_min: int = 20
    # and only rows above this share of the image's height are searched (see _guard_corridor)
    evidence_rows_fraction: float = 0.6
    evidence_margin_m: float = 0.06
    evidence_margin_px: float = 2.0
    # the pixel sizes above are for an image this wide; others are scaled to the image's width
    reference_width_px: int = 640

    def __post_init__(self) -> None:
        owner = type(self).__name__
        _positive(
            owner,
            merge_width_max_m=self.merge_width_max_m,
            evidence_rows_min=self.evidence_rows_min,
            blob_rows_min=self.blob_rows_min,
        )
        _fraction(
            owner,
            merge_disparity_share=self.merge_disparity_share,
            evidence_rows_fraction=self.evidence_rows_fraction,
        )
        for name in ("evidence_margin_px", "evidence_margin_m", "match_pitch_max_deg"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise VisionError(f"{owner}.{name} must be >= 0, got {v}")
        _positive(
            owner,
            depth_max_m=self.depth_max_m,
            downscale=self.downscale,
            num_disparities=self.num_disparities,
            block_px=self.block_px,
            texture_window_px=self.texture_window_px,
            floor_band_px=self.floor_band_px,
            floor_iterations=self.floor_iterations,
            floor_roll_max_deg=self.floor_roll_max_deg,
            floor_horizon_max_deg=self.floor_horizon_max_deg,
            blob_min_px=self.blob_min_px,
            vehicle_half_width_m=self.vehicle_half_width_m,
            vehicle_half_height_m=self.vehicle_half_height_m,
            reference_width_px=self.reference_width_px,
        )
        if self.num_disparities % 16:
            raise VisionError(f"{owner}.num_disparities must be a multiple of 16")
        if self.block_px % 2 == 0:
            raise VisionError(f"{owner}.block_px must be odd, got {self.block_px}")
        if self.blob_rows_min % 2 == 0:
            raise VisionError(f"{owner}.blob_rows_min must be odd, got {self.blob_rows_min}")
        _fraction(
            owner,
            floor_rows_fraction=self.floor_rows_fraction,
            floor_inliers_min=self.floor_inliers_min,
        )
        for name in ("edge_refine_px", "foot_reach_px"):
            if getattr(self, name) < 0:
                raise VisionError(f"{owner}.{name} must be >= 0, got {getattr(self, name)}")
        if not 50.0 <= self.near_disparity_percentile <= 100.0:
            raise VisionError(
                f"{owner}.near_disparity_percentile must be in [50, 100], "
                f"got {self.near_disparity_percentile}"
            )
