"""The obstacle task's recognition by binocular vision: stereo depth -> near blob -> state.

Stages: grey, downscale by ``downscale`` (area average), StereoSGBM disparity,
textureless pixels dropped, depth = fx * B / disparity, the near mask (depth
under ``depth_max_m``) minus the floor (a RANSAC plane in disparity space, see
vision.floor), its largest blob after an opening. The blob's box is
scaled back to full resolution; its left and right edges are snapped, row by
row, to the strongest grey step of the left image (the disparity map widens
objects, see _refine_sides) and a straight line is fitted through them. Its
bottom is extended to the row where it meets the floor plane (the floor band removes a
few rows of the object's foot) and snapped to a horizontal edge the same way,
within ``foot_reach_px``. The flight corridor is the spec's band at the obstacle's nearest
depth (a high percentile of the blob's disparities, ``near_disparity_percentile``);
left / right / clear follows pfcbg.states.classify_obstacle.
"""

import dataclasses
import math
from functools import lru_cache
from typing import cast

import cv2
import numpy as np
from numpy.typing import NDArray

from pfcbg.measures import BoundingBox, ImageMeasures, ObstacleMeasures, corridor_band_px
from pfcbg.states import ObstacleState, Task, classify_obstacle
from vision.config import ObstacleConfig, StereoCalibration
from vision.errors import VisionError
from vision.floor import FloorPlane, fit_floor
from vision.frame_check import frame_fault
from vision.image import as_uint8, check_bgr
from vision.result import VisionResult

DEFAULT_OBSTACLE_CONFIG = ObstacleConfig()
_EDGE_CONTRAST_MIN = 6.0  # mean grey step (8-bit) an edge must have to be snapped to
_FOOT_BAND_PX = 4  # the foot's step compares 4-row means: floor grid lines are thinner
# x per row by which an upright object's two side lines may differ in slope: 0.04 (about
# 2.3 deg) is over twice what perspective gives an upright pole's two sides (pitched by
# p, a vertical line at x px from the image centre has slope x tan(p) / fx: for sides
# 100 px apart at the 4 deg the hovering camera pitches at most, about 0.015); a roll
# tilts both sides alike. A lean of 0.07 over 480 rows already widens a box by 25 px.
_SIDES_PARALLEL_MAX = 0.04


@lru_cache(maxsize=4)
def _open_kernel(config: ObstacleConfig) -> NDArray[np.uint8]:
    """The near mask's opening: 3 columns by ``blob_rows_min`` rows. What is left of the
    mask is made of 3-wide, ``blob_rows_min``-tall runs: a matcher along horizontal
    epipolar lines has no evidence of its own for a horizontal streak (its disparity is a
    repeated texture's alias, e.g. a checkered floor at the horizon), so such a streak is
    neither an obstacle nor a bridge between one and a neighbour (docs/vision.md, step 5)."""
    return np.ones((config.blob_rows_min, 3), np.uint8)


@lru_cache(maxsize=4)
def _matcher(config: ObstacleConfig) -> cv2.StereoSGBM:
    channels = 1
    area = config.block_px * config.block_px * channels
    return cv2.StereoSGBM.create(
        minDisparity=0,
        numDisparities=config.num_disparities,
        blockSize=config.block_px,
        P1=8 * area,
        P2=32 * area,
        disp12MaxDiff=1,
        uniquenessRatio=config.uniqueness_ratio,
        speckleWindowSize=config.speckle_window_px,
        speckleRange=config.speckle_range_px,
        mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY,
    )


def matched_top_px(h_px: int, calibration: StereoCalibration, config: ObstacleConfig) -> int:
    """The first full-resolution row the stereo matcher looks at: a multiple of ``downscale``.

    Rows above it hold nothing the vehicle could hit that the rows below do not show as
    well. The search's nearest depth is Z_min = fx B / (downscale num_disparities) (2.6 m
    by default); the top of the vehicle's box is ``vehicle_half_height_m`` above the
    camera, and the vehicle holds its altitude while it steps sideways. So at any depth
    the search spans, a point the vehicle could hit is seen at most atan(half height /
    Z_min) above the optical axis (3.9 deg), or that plus ``match_pitch_max_deg`` with the
    camera pitched nose-down: row H / 2 - fx tan(7.9 deg), 164 of 480 (square pixels, the
    principal point at mid-height). An object reaching down into the path from above
    (hanging) shows there and in the rows above it; ``evidence_rows_min`` of those are
    matched too, so the safety rule still sees it: the first matched row is 122.
    ``match_pitch_max_deg`` 90 matches every row.
    """
    s = config.downscale
    z_min_m = calibration.fx_px * calibration.baseline_m / (s * config.num_disparities)
    up_rad = math.atan(config.vehicle_half_height_m / z_min_m)
    up_rad += math.radians(config.match_pitch_max_deg)
    if up_rad >= math.pi / 2:
        return 0
    path_top_px = h_px / 2 - calibration.fx_px * math.tan(up_rad)
    return max(0, math.floor(path_top_px / s - config.evidence_rows_min) * s)


def disparity_px(
    left_grey: NDArray[np.uint8],
    right_grey: NDArray[np.uint8],
    config: ObstacleConfig,
    top_px: int = 0,
) -> NDArray[np.float32]:
    """Disparity in full-resolution pixels on the downscaled grid (float32).

    NaN where the matcher found none, where the left image has no texture to match, and
    above row ``top_px`` (full resolution, a multiple of ``downscale``), which is not matched.
    """
    s = config.downscale
    if s > 1:
        size = (left_grey.shape[1] // s, left_grey.shape[0] // s)
        left_grey = as_uint8(cv2.resize(left_grey, size, interpolation=cv2.INTER_AREA))
        right_grey = as_uint8(cv2.resize(right_grey, size, interpolation=cv2.INTER_AREA))
    r0 = top_px // s
    disp = np.full(left_grey.shape, np.nan, np.float32)
    left_grey, right_grey = left_grey[r0:], right_grey[r0:]  # row views: no copy
    raw = _matcher(config).compute(left_grey, right_grey)  # fixed point, 4 fractional bits
    matched = disp[r0:]
    np.multiply(raw, np.float32(s / 16.0), out=matched, casting="unsafe")
    grad = cv2.convertScaleAbs(cv2.Sobel(left_grey, cv2.CV_16S, 1, 0, ksize=3))
    k = config.texture_window_px
    texture = cv2.blur(grad, (k, k))
    matched[(raw <= 0) | (texture < config.texture_min)] = np.nan
    return disp


def _floor(
    disp: NDArray[np.float32], calibration: StereoCalibration, config: ObstacleConfig
) -> FloorPlane | None:
    """The floor plane over the lower rows, in full-resolution pixel coordinates."""
    s = config.downscale
    hs, ws = disp.shape
    baseline_m = calibration.baseline_m
    # the floor's horizon: the principal row (mid-height), moved by the pitch
    reach_px = calibration.fx_px * math.tan(math.radians(config.floor_horizon_max_deg))
    horizon = (ws * s / 2, hs * s / 2 - reach_px, hs * s / 2 + reach_px)
    row0 = int(hs * (1.0 - config.floor_rows_fraction))
    sub = disp[row0::2, ::2]
    rows, cols = np.nonzero(np.isfinite(sub))
    if len(rows) < 50:
        return None
    y = (row0 + 2 * rows + 0.5) * s
    x = (2 * cols + 0.5) * s
    d = sub[rows, cols].astype(np.float64)
    rng = np.random.default_rng(config.floor_seed)
    return fit_floor(
        x,
        y,
        d,
        band=config.floor_band_px,
        iterations=config.floor_iterations,
        inliers_min=config.floor_inliers_min,
        tilt_max=float(np.tan(np.radians(config.floor_roll_max_deg))),
        # a floor seen from higher than depth_max_m has no pixel nearer than that
        slope_min=baseline_m / config.depth_max_m,
        horizon=horizon,
        rng=rng,
    )


def _edge_line(
    grey: NDArray[np.uint8],
    rows_px: NDArray[np.integer],
    guess_px: NDArray[np.integer],
    lo_px: int,
    hi_px: int,
    band_px: int = 1,
    slope: float | None = None,
) -> tuple[float, float] | None:
    """A straight object edge x = a y + b from the strongest grey step near each row's guess.

    ``slope``: a given a (the other side's), and b the median of x - a y over the rows.

    Row i is searched over the column boundaries guess_px[i] + [lo_px, hi_px]; the
    step at boundary x is |mean(grey[x - band, x)) - mean(grey[x, x + band))|, so a
    wider band prefers an edge between two regions to a thin line (a floor grid
    line) of stronger contrast. Rows whose strongest step is under
    _EDGE_CONTRAST_MIN are dropped; a Huber line fit over the rest ignores the rows
    that caught an inner stripe or a floor line.
    """
    w_px = grey.shape[1]
    offs = np.arange(lo_px, hi_px + 1)
    cols = np.clip(guess_px[:, None].astype(np.int64) + offs[None, :], band_px, w_px - band_px)
    if band_px == 1:  # the one-pixel step: no means to take
        r = rows_px[:, None]
        after = grey[r, cols].astype(np.float32)
        before = grey[r, cols - 1].astype(np.float32)
    else:
        side = np.arange(band_px)
        r = rows_px[:, None, None]
        after = grey[r, cols[:, :, None] + side].astype(np.float32).mean(axis=2)
        before = grey[r, cols[:, :, None] - 1 - side].astype(np.float32).mean(axis=2)
    step = np.abs(after - before)  # step at the boundary x = col (between col - 1 and col)
    best = np.argmax(step, axis=1)
    strong = step[np.arange(len(rows_px)), best] >= _EDGE_CONTRAST_MIN
    if np.count_nonzero(strong) < 5:
        return None
    ys = rows_px[strong].astype(np.float32) + 0.5
    xs = cols[np.arange(len(rows_px)), best][strong].astype(np.float32)
    if slope is not None:
        return slope, float(np.median(xs - np.float32(slope) * ys))
    vx, vy, x0, y0 = cv2.fitLine(np.column_stack([xs, ys]), cv2.DIST_HUBER, 0, 0.01, 0.01).ravel()
    if abs(vy) < 1e-6:
        return None
    a = float(vx / vy)
    return a, float(x0 - a * y0)


@lru_cache(maxsize=8)
def scaled_obstacle_config(config: ObstacleConfig, image_w_px: int) -> ObstacleConfig:
    """``config`` with its sizes scaled from ``reference_width_px`` to an image ``image_w_px`` wide.

    The downscale grows with the width so that the disparity search spans the
    same depths (fx grows with the width at a given field of view); the blob's
    least area and the edge searches' reaches scale as sizes in the image.
    """
    k = image_w_px / config.reference_width_px
    if k == 1.0:
        return config
    return dataclasses.replace(
        config,
        downscale=max(1, round(config.downscale * k)),
        blob_min_px=max(4, round(config.blob_min_px * k * k)),
        edge_refine_px=round(config.edge_refine_px * k),
        foot_reach_px=round(config.foot_reach_px * k),
        reference_width_px=image_w_px,
    )


def recognise_obstacle(
    left_bgr: NDArray[np.uint8],
    right_bgr: NDArray[np.uint8],
    calibration: StereoCalibration,
    config: ObstacleConfig = DEFAULT_OBSTACLE_CONFIG,
) -> VisionResult:
    """The obstacle state seen by a rectified stereo pair (left image is the reference)."""
    left_bgr = check_bgr(left_bgr, "left_bgr")
    right_bgr = check_bgr(right_bgr, "right_bgr")
    if left_bgr.shape != right_bgr.shape:
        raise VisionError(f"stereo images differ in size: {left_bgr.shape} vs {right_bgr.shape}")
    h_px, w_px = left_bgr.shape[:2]
    config = scaled_obstacle_config(config, w_px)
    s = config.downscale
    if w_px // s < config.num_disparities + config.block_px or h_px // s < config.block_px:
        raise VisionError(f"image {w_px}x{h_px} px is too small for the stereo search")
    fault = frame_fault(left_bgr) or frame_fault(right_bgr)
    if fault is not None:
        return unusable_result(w_px, h_px, fault, calibration, config)
    left_grey = as_uint8(cv2.cvtColor(left_bgr, cv2.COLOR_BGR2GRAY))
    right_grey = as_uint8(cv2.cvtColor(right_bgr, cv2.COLOR_BGR2GRAY))
    top_px = matched_top_px(h_px, calibration, config)
    disp = disparity_px(left_grey, right_grey, config, top_px)
    fx_baseline_px_m = calibration.fx_px * calibration.baseline_m
    with np.errstate(invalid="ignore"):
        near = disp > fx_baseline_px_m / config.depth_max_m
    plane = _floor(disp, calibration, config) if config.floor_rejection else None
    if plane is not None:
        hs, ws = disp.shape
        yy = ((np.arange(hs, dtype=np.float32) + 0.5) * s)[:, None]
        xx = ((np.arange(ws, dtype=np.float32) + 0.5) * s)[None, :]
        with np.errstate(invalid="ignore"):
            on_floor = np.abs(disp - plane.disparity(xx, yy)) <= config.floor_band_px
        near &= ~on_floor
    near_u8 = cv2.morphologyEx(near.astype(np.uint8), cv2.MORPH_OPEN, _open_kernel(config))
    # the labels alone, areas by counting: connectedComponentsWithStats costs several
    # times more (it also sums every component's centroid)
    n, labels = cv2.connectedComponents(near_u8, connectivity=8)
    measures = _no_obstacle(w_px, h_px)
    if n > 1:
        areas_px = np.bincount(labels.ravel(), minlength=n)
        k = 1 + int(np.argmax(areas_px[1:]))
        if areas_px[k] * s * s >= config.blob_min_px:
            # connectedComponents labels are CV_32S
            blob = _merge_pieces(
                cast("NDArray[np.int32]", labels), areas_px, k, disp, calibration, config
            )
            measures = _blob_measures(
                disp, blob, _box(blob), left_grey, plane, calibration, config, top_px
            )
    measures = _guard_corridor(measures, near, disp, plane, calibration, config)
    state = classify_obstacle(measures)
    return VisionResult(
        task=Task.OBSTACLE, state=state, category=None, measures=measures, found=measures.found
    )


def _merge_pieces(
    labels: NDArray[np.int32],
    areas: NDArray[np.int64],
    k: int,
    disp: NDArray[np.float32],
    calibration: StereoCalibration,
    config: ObstacleConfig,
) -> NDArray[np.bool_]:
    """The largest blob ``k`` united with the near components that are pieces of the same
    object: mean disparity within ``merge_disparity_share`` of the blob's, rows overlapping
    by half the shorter, and the union no wider than ``merge_width_max_m`` at that disparity
    (a pole whose face has no texture shows only its outline edges: two components)."""
    s = config.downscale
    blob: NDArray[np.bool_] = labels == k
    least = max(4, config.blob_min_px // (4 * s * s))  # a quarter of a blob's least area
    areas = areas.copy()
    areas[[0, k]] = 0
    candidates = [int(c) for c in np.argsort(-areas)[:4] if areas[c] >= least]
    if not candidates:
        return blob
    d_k = float(np.mean(disp[blob]))
    width_max = d_k * config.merge_width_max_m / calibration.baseline_m / s  # downscaled px
    x0, y0, bw, bh = _box(blob)
    x1, y1 = x0 + bw, y0 + bh
    for c in candidates:
        piece = labels == c
        if abs(float(np.mean(disp[piece])) - d_k) > config.merge_disparity_share * d_k:
            continue
        cx0, cy0, cw, ch = _box(piece)
        cx1, cy1 = cx0 + cw, cy0 + ch
        if min(y1, cy1) - max(y0, cy0) < 0.5 * min(bh, ch):
            continue
        if max(x1, cx1) - min(x0, cx0) > width_max:
            continue
        blob |= piece
        x0, x1, y0, y1 = min(x0, cx0), max(x1, cx1), min(y0, cy0), max(y1, cy1)
        bh = y1 - y0
    return blob


def _guard_corridor(
    measures: ObstacleMeasures,
    near: NDArray[np.bool_],
    disp: NDArray[np.float32],
    plane: FloorPlane | None,
    calibration: StereoCalibration,
    config: ObstacleConfig,
) -> ObstacleMeasures:
    """The safety rule: not CLEAR while near evidence stands inside the corridor.

    Each pixel of the near mask (floor removed, before the opening) is tested against the
    corridor at its OWN depth: |x - W / 2| <= d * (half_width + margin) / B (+ a margin in
    pixels), since the
    corridor's half width fx * half_width / Z is d * half_width / B. A downscaled column
    with at least ``evidence_rows_min`` such pixels is evidence. When the box says CLEAR and
    there is evidence, the box is widened over the evidence (or made of it, when nothing
    was found) and the corridor taken at the nearer of the two depths: the call becomes
    LEFT or RIGHT, a cautious one. Evidence never turns a LEFT or RIGHT call into another.

    Only rows above the near floor are searched: above ``evidence_rows_fraction`` of the
    height (a hovering camera, pitched 4 deg at most, sees the floor nearer than 6 m from
    1.1 m up only below 0.63 H) and, with a floor plane, above its ``depth_max_m`` line
    (where the plane's disparity is fx B / depth_max_m): below, what the floor band missed
    of the floor is near too. Nothing the vehicle could hit is lost: an object standing on
    the floor at depth Z shows above the line when it is taller than h (1 - Z /
    depth_max_m), above 0.6 H when it reaches 0.1 H Z / fy below the camera, and to touch
    the vehicle's box it must reach its bottom, 0.175 m below the camera.
    """
    if classify_obstacle(measures) is not ObstacleState.CLEAR:
        return measures
    w_ds = disp.shape[1]
    s = config.downscale
    w_px, h_px = measures.image.image_w_px, measures.image.image_h_px
    hw_m = config.vehicle_half_width_m
    xx = ((np.arange(w_ds, dtype=np.float32) + 0.5) * s - w_px / 2)[None, :]
    y_max = config.evidence_rows_fraction * h_px
    if plane is not None and plane.b > 0.0:
        d_near = calibration.fx_px * calibration.baseline_m / config.depth_max_m
        x_far = w_px / 2 + np.sign(plane.a) * w_px / 4  # the higher end of the line
        y_max = min(y_max, (d_near - plane.a * x_far - plane.c) / plane.b)
    rows_max = int(np.clip(np.floor(y_max / s) - 1, 0, disp.shape[0]))
    # only the columns the widest corridor can reach (the largest disparity the search finds)
    per_disp = (hw_m + config.evidence_margin_m) / calibration.baseline_m
    reach_px = s * config.num_disparities * per_disp + config.evidence_margin_px
    c0 = int(np.clip(np.floor((w_px / 2 - reach_px) / s), 0, w_ds))
    c1 = int(np.clip(np.ceil((w_px / 2 + reach_px) / s), c0, w_ds))
    xx = xx[:, c0:c1]
    with np.errstate(invalid="ignore"):
        inside = near[:rows_max, c0:c1] & (
            np.abs(xx)
            <= disp[:rows_max, c0:c1] * np.float32(per_disp) + np.float32(config.evidence_margin_px)
        )
    counts = np.count_nonzero(inside, axis=0)
    cols = np.flatnonzero(counts >= config.evidence_rows_min)
    if len(cols) == 0:
        return measures
    ev = inside[:, cols]
    rows = np.flatnonzero(ev.any(axis=1))
    ev_disp_px = float(
        np.percentile(disp[:rows_max, c0:c1][:, cols][ev], config.near_disparity_percentile)
    )
    cols = cols + c0
    ev_depth_m = calibration.fx_px * calibration.baseline_m / ev_disp_px
    x0, x1 = float(cols[0] * s), float(min(w_px, (cols[-1] + 1) * s))
    y0, y1 = float(rows[0] * s), float(min(h_px, (rows[-1] + 1) * s))
    b = measures.image.bbox
    depth_m = ev_depth_m
    if b is not None and measures.depth_m is not None:
        x0, x1 = min(x0, b.x_min_px), max(x1, b.x_max_px)
        y0, y1 = min(y0, b.y_min_px), max(y1, b.y_max_px)
        depth_m = min(depth_m, measures.depth_m)
    lo, hi = corridor_band_px(w_px, calibration.fx_px, depth_m, hw_m)
    return ObstacleMeasures(ImageMeasures(w_px, h_px, BoundingBox(x0, y0, x1, y1)), depth_m, lo, hi)


def _box(blob: NDArray[np.bool_]) -> tuple[int, int, int, int]:
    """(x, y, w, h) of a mask's lit pixels (the downscaled grid), as cv2.CC_STAT_* give them."""
    cols = np.flatnonzero(blob.any(axis=0))
    rows = np.flatnonzero(blob.any(axis=1))
    return int(cols[0]), int(rows[0]), int(cols[-1] - cols[0] + 1), int(rows[-1] - rows[0] + 1)


def _refine_sides(
    grey: NDArray[np.uint8],
    blob: NDArray[np.bool_],
    box: tuple[float, float, float, float],
    blob_disp_px: float,
    config: ObstacleConfig,
) -> tuple[float, float]:
    """The blob's left and right extremes, snapped to the left image's edges at full resolution.

    Each downscaled row of the blob gives a guess at its left and right ends; the
    disparity map widens the object on its left by up to its disparity (background
    seen by the left camera only, occluded in the right) and on both sides by about
    half a block, so the left search spans [-r, disparity + r] px, the right [-r, r].
    A line fitted through the snapped points is evaluated at the blob's top and
    bottom rows (a rolled vehicle sees a vertical edge tilted). The two sides of an
    upright object are parallel in the image, within ``_SIDES_PARALLEL_MAX`` in x per
    row: when the fitted lines are not, the steeper one caught something else (a floor
    line, a texture's step) over part of its rows, and that side takes the other's slope
    through the median of its own points.
    """
    x0, x1, y0, y1 = box
    h_px, w_px = grey.shape
    s = config.downscale
    r = config.edge_refine_px
    rows_s = np.nonzero(blob.any(axis=1))[0][::2]
    if len(rows_s) < 5:
        return x0, x1
    sub = blob[rows_s]
    first = np.argmax(sub, axis=1)
    last = sub.shape[1] - np.argmax(sub[:, ::-1], axis=1)
    rows = np.minimum(rows_s * s + s // 2, h_px - 1)
    ends = (y0 + 0.5, y1 - 0.5)
    left_reach = (first * s, -r, round(blob_disp_px) + r)
    right_reach = (last * s, -r, r)
    left = _edge_line(grey, rows, *left_reach) if x0 > 0 else None
    right = _edge_line(grey, rows, *right_reach) if x1 < w_px else None
    if left is not None and right is not None and abs(left[0] - right[0]) > _SIDES_PARALLEL_MAX:
        if abs(left[0]) > abs(right[0]):
            left = _edge_line(grey, rows, *left_reach, slope=right[0])
        else:
            right = _edge_line(grey, rows, *right_reach, slope=left[0])
    if left is not None:
        x0 = max(0.0, min(left[0] * y + left[1] for y in ends))
    if right is not None:
        x1 = min(float(w_px), max(right[0] * y + right[1] for y in ends))
    return x0, x1


def _refine_foot(
    grey: NDArray[np.uint8], box: tuple[float, float, float, float], reach_px: int
) -> float:
    """The blob's bottom, snapped to the strongest horizontal grey edge within ``reach_px``.

    The same edge search as the sides, on the transposed image, over the middle
    60 % of the blob's columns, with 4-row means; the fitted line is evaluated at
    both ends. The reach is wide because the blob's bottom is uncertain both ways:
    the floor band can cut the object's foot short, and a floor plane that was
    not found leaves floor in the blob down to the image's bottom. When no edge
    is found and the image's bottom is within reach, the object goes on out of view.
    """
    x0, x1, y0, y1 = box
    h_px, w_px = grey.shape
    c0, c1 = int(x0 + 0.2 * (x1 - x0)), int(x1 - 0.2 * (x1 - x0))
    cols = np.arange(max(c0, 0), min(c1, w_px), 2)
    lo = max(-reach_px, round(y0) + _FOOT_BAND_PX - round(y1))  # not above the blob's top
    hi = min(reach_px, h_px - _FOOT_BAND_PX - round(y1))
    if len(cols) < 5 or lo > hi:
        return y1
    guess = np.full(len(cols), round(y1))
    line = _edge_line(grey.T, cols, guess, lo, hi, _FOOT_BAND_PX)  # a view: no copy
    if line is None:
        # no edge between the object and what is below it: it goes on out of view
        return float(h_px) if h_px - y1 <= reach_px else y1
    foot = max(line[0] * (x + 0.5) + line[1] for x in (x0, x1))
    return min(float(h_px), max(y0, foot))


def unusable_result(
    w_px: int, h_px: int, fault: str, calibration: StereoCalibration, config: ObstacleConfig
) -> VisionResult:
    """The cautious call on an unusable pair: nothing is known, so the obstacle may be
    anywhere nearer than depth_max_m: a box over the whole image at that depth, which
    overlaps the corridor (the state is RIGHT: its centre is the image's; never CLEAR)."""
    lo, hi = corridor_band_px(
        w_px, calibration.fx_px, config.depth_max_m, config.vehicle_half_width_m
    )
    box = BoundingBox(0.0, 0.0, float(w_px), float(h_px))
    measures = ObstacleMeasures(ImageMeasures(w_px, h_px, box), config.depth_max_m, lo, hi)
    return VisionResult(
        task=Task.OBSTACLE,
        state=classify_obstacle(measures),
        category=None,
        measures=measures,
        found=measures.found,  # the whole image is taken for the obstacle
        fault=fault,
    )


def _no_obstacle(w_px: int, h_px: int) -> ObstacleMeasures:
    return ObstacleMeasures(ImageMeasures(w_px, h_px, None), None, None, None)


def _blob_measures(
    disp: NDArray[np.float32],
    blob: NDArray[np.bool_],
    stat: tuple[int, int, int, int],
    left_grey: NDArray[np.uint8],
    plane: FloorPlane | None,
    calibration: StereoCalibration,
    config: ObstacleConfig,
    top_px: int = 0,
) -> ObstacleMeasures:
    """The blob's box, refined to the left image's edges, and its depth and corridor.

    A blob that reaches the first matched row ``top_px`` goes on above it, as one that
    reaches the image's top goes on out of view: its box starts at the image's top, and
    its straight side lines are taken up to there (a rolled vehicle sees a pole tilted:
    its top is where it reaches farthest to one side).
    """
    h_px, w_px = left_grey.shape
    s = config.downscale
    bx, by, bw, bh = stat
    x0, x1 = float(bx * s), float(min(w_px, (bx + bw) * s))
    y0, y1 = float(by * s), float(min(h_px, (by + bh) * s))
    if y0 <= top_px:
        y0 = 0.0
    # the median places the edge and foot searches; the corridor is at the obstacle's
    # NEAREST depth (the spec's, as the ground truth's): a high percentile of its
    # disparities, which a visible side face (farther) does not push back as it does the median
    blob_disps_px = disp[blob]
    blob_disp_px = float(np.median(blob_disps_px))
    near_disp_px = float(np.percentile(blob_disps_px, config.near_disparity_percentile))
    depth_m = calibration.fx_px * calibration.baseline_m / near_disp_px
    if config.edge_refine_px > 0:
        x0, x1 = _refine_sides(left_grey, blob, (x0, x1, y0, y1), blob_disp_px, config)
    if plane is not None and y1 < h_px:
        # the row where the floor's disparity equals the blob's: its foot, if the
        # floor band is what cut the blob short of it
        xc = 0.5 * (x0 + x1)
        y_foot = (blob_disp_px - plane.a * xc - plane.c) / plane.b
        if y1 <= y_foot <= y1 + config.floor_band_px / plane.b + 2 * s:
            y1 = min(float(h_px), y_foot)
    if config.foot_reach_px > 0:
        y1 = _refine_foot(left_grey, (x0, x1, y0, y1), config.foot_reach_px)
    # the refinements only move edges to image features; keep the box a box whatever they did
    x0, x1 = (float(np.clip(v, 0.0, w_px)) for v in sorted((x0, x1)))
    y0, y1 = (float(np.clip(v, 0.0, h_px)) for v in sorted((y0, y1)))
    lo, hi = corridor_band_px(w_px, calibration.fx_px, depth_m, config.vehicle_half_width_m)
    bbox = BoundingBox(x0, y0, x1, y1)
    return ObstacleMeasures(ImageMeasures(w_px, h_px, bbox), depth_m, lo, hi)
