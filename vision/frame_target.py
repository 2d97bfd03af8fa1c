"""Finding a coloured frame (the window's, the door's) in one BGR image.

The stages follow the paper's window recognition (Sec. "The UAV Flying Through
Window Task"): colour threshold in HSV and binarisation, erosion then dilation,
a coarse image of ``block_px`` x ``block_px`` blocks to search in, the target's
edges by the Hough transform. They run on the image area-averaged to half size
(``search_width_min_px``), and the found box's sides are refined at full
resolution, so that the box is the full-resolution mask's. See FrameTargetConfig
for the parameters.

Pixel convention (as pfcbg.measures): pixel (col, row) covers [col, col + 1) x
[row, row + 1), so a mask whose first lit column is c has x_min = c and whose
last lit column is c has x_max = c + 1.
"""

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from numpy.typing import NDArray

from pfcbg.measures import BoundingBox
from vision.config import FrameTargetConfig, HsvRange
from vision.image import as_uint8
from vision.result import EdgeSegment


@dataclass(frozen=True, slots=True)
class FrameTarget:
    """One detected frame: its visible bounding box, straight edges and shape figures."""

    bbox: BoundingBox
    edges: tuple[EdgeSegment, ...]
    colour_px: int  # pixels of the target colour inside the outline's bounding rectangle
    hull_fill: float  # colour_px / area of the outline's convex hull: ~0.3 for a frame


@lru_cache(maxsize=8)
def _kernel(size_px: int) -> NDArray[np.uint8]:
    return as_uint8(cv2.getStructuringElement(cv2.MORPH_RECT, (size_px, size_px)))


def _in_colour(image_bgr: NDArray[np.uint8], colour: HsvRange) -> NDArray[np.uint8]:
    """The binarised (0/255) HSV threshold of ``image_bgr``, before any morphology."""
    hsv = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2HSV)
    lo_sv = (colour.sat_min, colour.val_min)
    hi_sv = (colour.sat_max, colour.val_max)
    if colour.hue_min <= colour.hue_max:
        return as_uint8(cv2.inRange(hsv, (colour.hue_min, *lo_sv), (colour.hue_max, *hi_sv)))
    # the hue range wraps through 0
    return as_uint8(
        cv2.bitwise_or(
            cv2.inRange(hsv, (colour.hue_min, *lo_sv), (179, *hi_sv)),
            cv2.inRange(hsv, (0, *lo_sv), (colour.hue_max, *hi_sv)),
        )
    )


def colour_mask(
    image_bgr: NDArray[np.uint8], colour: HsvRange, morph_kernel_px: int
) -> NDArray[np.uint8]:
    """The binarised (0/255) colour mask after one erosion and one dilation."""
    k = _kernel(morph_kernel_px)
    return as_uint8(cv2.dilate(cv2.erode(_in_colour(image_bgr, colour), k), k))


def _grown_box(
    stat: NDArray[np.int32], image_wh: tuple[int, int], grid_wh: tuple[int, int]
) -> tuple[int, int, int, int]:
    """Full-resolution (x0, y0, x1, y1) of a block component's box grown by one block."""
    (w_px, h_px), (gw, gh) = image_wh, grid_wh
    sx, sy = w_px / gw, h_px / gh
    bx, by, bw, bh = (int(v) for v in stat[:4])
    x0 = max(0, int((bx - 1) * sx))
    y0 = max(0, int((by - 1) * sy))
    x1 = min(w_px, math.ceil((bx + bw + 1) * sx))
    y1 = min(h_px, math.ceil((by + bh + 1) * sy))
    return x0, y0, x1, y1


def _coarse_regions(
    mask: NDArray[np.uint8], cfg: FrameTargetConfig
) -> list[tuple[int, int, int, int]]:
    """Full-resolution ROIs (x0, y0, x1, y1) of the largest connected regions of the block image.

    Each ROI is its region's blocks grown by one block on every side, so that the
    target's pixels in sparsely filled border blocks stay inside it.
    """
    h_px, w_px = mask.shape
    gw, gh = math.ceil(w_px / cfg.block_px), math.ceil(h_px / cfg.block_px)
    coarse = as_uint8(cv2.resize(mask, (gw, gh), interpolation=cv2.INTER_AREA))
    lit = (coarse >= cfg.block_fill_min * 255.0).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(lit, connectivity=8)
    if n <= 1:
        return []
    weight = np.bincount(labels.ravel(), weights=coarse.ravel().astype(np.float64), minlength=n)
    order = sorted(range(1, n), key=lambda i: -weight[i])[: cfg.max_candidates]
    return [_grown_box(stats[i], (w_px, h_px), (gw, gh)) for i in order]


def _hough_edges(
    outline_xy: NDArray[np.int_],
    roi: tuple[int, int, int, int],
    image_wh: tuple[int, int],
    cfg: FrameTargetConfig,
) -> tuple[EdgeSegment, ...]:
    """Straight edges of an outline: probabilistic Hough, coarse, then refined at full resolution.

    ``outline_xy`` is N x 2 (x, y) in full-resolution pixels. Outline points on the
    image border are left out: the border is where the view ends, not an edge.
    The Hough transform runs on the outline drawn at 1 / ``hough_downscale``
    resolution (its thresholds scaled alike); each segment, longest first, then
    claims the full-resolution outline points within ``refine_band_px`` of it
    not claimed yet, and a least-squares line through them is the edge.
    """
    x0, y0, x1, y1 = roi
    w_px, h_px = image_wh
    b = cfg.border_band_px
    inner = outline_xy[
        (outline_xy[:, 0] > b - 1)
        & (outline_xy[:, 0] < w_px - b)
        & (outline_xy[:, 1] > b - 1)
        & (outline_xy[:, 1] < h_px - b)
    ]
    if len(inner) < cfg.hough_length_min_px:
        return ()
    k = cfg.hough_downscale
    edge_img = np.zeros(((y1 - y0) // k + 1, (x1 - x0) // k + 1), np.uint8)
    edge_img[(inner[:, 1] - y0) // k, (inner[:, 0] - x0) // k] = 255
    segs = cv2.HoughLinesP(
        edge_img,
        cfg.hough_rho_px,
        math.radians(cfg.hough_theta_deg),
        max(2, cfg.hough_votes_min // k),
        minLineLength=max(2, cfg.hough_length_min_px // k),
        maxLineGap=max(1, cfg.hough_gap_max_px // k),
    )
    if segs is None:
        return ()
    # back to full-resolution pixel coordinates (centre of each coarse pixel)
    segs = (segs.reshape(-1, 4).astype(np.float32) + 0.5) * k - 0.5
    segs += np.array([x0, y0, x0, y0], np.float32)
    dxy = segs[:, 2:] - segs[:, :2]
    lengths = np.hypot(dxy[:, 0], dxy[:, 1])
    keep = lengths > 0
    segs, dxy, lengths = segs[keep], dxy[keep], lengths[keep]
    unit = dxy / lengths[:, None]
    pts = inner[:: cfg.refine_stride].astype(np.float32)
    # along / across each segment from its first end: unit . (p - s0) and unit x (p - s0),
    # as (segments x 2) @ (2 x points) products
    normal = np.column_stack([-unit[:, 1], unit[:, 0]])
    pts_t = np.ascontiguousarray(pts.T)
    along = unit @ pts_t - np.einsum("ij,ij->i", unit, segs[:, :2])[:, None]
    across = np.abs(normal @ pts_t - np.einsum("ij,ij->i", normal, segs[:, :2])[:, None])
    gap = cfg.hough_gap_max_px
    half = lengths[:, None] / 2
    near_all = (across <= cfg.refine_band_px) & (np.abs(along - half) <= half + gap)
    need = cfg.hough_length_min_px / cfg.refine_stride
    reach = np.count_nonzero(near_all, axis=1)  # points near each segment, claimed or not
    free = np.ones(len(pts), bool)
    free_n = len(pts)
    edges = []
    for i in np.argsort(-lengths):
        if free_n < need:
            break
        if reach[i] < need:
            continue
        near = near_all[i] & free
        n_near = int(np.count_nonzero(near))
        if n_near < need:
            continue
        free_n -= n_near
        free ^= near  # near is within free: clears its points
        p = pts[near]
        line = cv2.fitLine(p, cv2.DIST_L2, 0, 0.01, 0.01).ravel()
        vx, vy, cx, cy = (float(v) for v in line)
        t = p @ line[:2]  # positions along the line, from the origin
        c = cx * vx + cy * vy
        t0, t1 = float(t.min()) - c, float(t.max()) - c
        edges.append(
            EdgeSegment(
                float(cx + vx * t0), float(cy + vy * t0), float(cx + vx * t1), float(cy + vy * t1)
            )
        )
        if len(edges) >= cfg.max_edges:
            break
    return tuple(edges)


@lru_cache(maxsize=16)
def scaled_config(cfg: FrameTargetConfig, image_w_px: int) -> FrameTargetConfig:
    """``cfg`` with its sizes scaled from ``reference_width_px`` to an image ``image_w_px`` wide.

    Blocks, areas, bar widths and Hough lengths are sizes of the target in the
    image, so they scale with the resolution; the erosion kernel and the refit
    band are about pixels themselves and do not.
    """
    k = image_w_px / cfg.reference_width_px
    if k == 1.0:
        return cfg
    return dataclasses.replace(
        cfg,
        block_px=max(2, round(cfg.block_px * k)),
        min_area_px=max(4, round(cfg.min_area_px * k * k)),
        hough_votes_min=max(4, round(cfg.hough_votes_min * k)),
        hough_length_min_px=max(4, round(cfg.hough_length_min_px * k)),
        hough_gap_max_px=max(1, round(cfg.hough_gap_max_px * k)),
        # the Hough image's pixels may not grow beyond the refit band's reach
        hough_downscale=max(1, round(cfg.hough_downscale * min(k, 1.0))),
        bar_width_max_px=cfg.bar_width_max_px * k,
        reference_width_px=image_w_px,
    )


def search_downscale(w_px: int, h_px: int, cfg: FrameTargetConfig) -> int:
    """The factor by which the search image is smaller: the largest whole k that divides
    both sides and leaves the search at least ``search_width_min_px`` wide (1: none)."""
    k = max(1, w_px // cfg.search_width_min_px)
    while k > 1 and (w_px % k or h_px % k):
        k -= 1
    return k


def find_frame_target(image_bgr: NDArray[np.uint8], cfg: FrameTargetConfig) -> FrameTarget | None:
    """The target frame in ``image_bgr`` (already checked), or None when there is none.

    The search runs on the image area-averaged down by k (search_downscale), its sizes
    scaled alike, and judges its candidates there. A solid one it accepts (a bar of a
    frame cut by the border) has its box refined at full resolution; one it rejects on
    the border (a corner whose shape the averaging blurs) is judged again at full
    resolution in its region; bars on the border too thin for the search's opening are
    taken from full-resolution strips along the border (_border_slivers) where they can
    matter. The winner's box sides are refined at full resolution (_refined_box), so the
    box is the full-resolution mask's.
    """
    h_px, w_px = image_bgr.shape[:2]
    k = search_downscale(w_px, h_px, cfg)
    if k == 1:
        return _search(colour_mask(image_bgr, cfg.colour, cfg.morph_kernel_px), cfg)
    small = as_uint8(cv2.resize(image_bgr, (w_px // k, h_px // k), interpolation=cv2.INTER_AREA))
    mask = colour_mask(small, cfg.colour, cfg.morph_kernel_px)
    small_cfg, full = scaled_config(cfg, w_px // k), _FullResolution(image_bgr, cfg, k)
    found = _search(mask, small_cfg, full)
    # a sliver on the border matters where nothing was found (on any border), or as a
    # door's far jamb beside a frame cut by the top or a side (merge_bars; never on the
    # bottom, which joins no pieces); it is searched for only then
    borders: set[str] = set()
    if found is None:
        borders = {"left", "top", "right", "bottom"}
    elif cfg.merge_bars and _borders(found.bbox, (w_px, h_px)) - {"bottom"}:
        borders = {"left", "top", "right"}
    if borders and _border_slivers(mask, image_bgr, cfg, k, borders):
        found = _search(mask, small_cfg, full)
    if found is None:
        return None
    return dataclasses.replace(found, bbox=_refined_box(image_bgr, found.bbox, k, cfg))


@dataclass(frozen=True, slots=True)
class _FullResolution:
    """The full-resolution image behind a search at 1 / ``k`` size."""

    image_bgr: NDArray[np.uint8]
    cfg: FrameTargetConfig  # unscaled: scaled to the image's width where used
    k: int


def _search(
    mask: NDArray[np.uint8], cfg: FrameTargetConfig, full: _FullResolution | None = None
) -> FrameTarget | None:
    """The target frame in a colour mask; ``cfg`` scaled to its width.

    Without ``full`` the result is in the mask's pixels; with it, in the full image's: a
    solid candidate accepted here has its box refined at full resolution, one rejected
    here is judged again there.
    """
    h_px, w_px = mask.shape
    cfg = scaled_config(cfg, w_px)
    candidates: list[tuple[tuple[bool, bool, int], FrameTarget]] = []
    seen: set[tuple[float, float, float, float]] = set()  # boxes, in the mask's pixels
    seen_full: set[tuple[float, float, float, float]] = set()  # and in the full image's
    for roi in _coarse_regions(mask, cfg):
        x0, y0, x1, y1 = roi
        target, solid_rejected = _candidate(mask[y0:y1, x0:x1], roi, (w_px, h_px), cfg, seen)
        if full is not None:
            if target is not None:
                target = _scaled_up(target, full.k)
                if target.hull_fill > cfg.frame_fill_max:  # a bar: its box the full image's
                    box = _refined_box(full.image_bgr, target.bbox, full.k, full.cfg)
                    target = dataclasses.replace(target, bbox=box)
            elif solid_rejected:  # the half-size blur may have made it look so
                target = _full_resolution_candidate(full, roi, seen_full)
        if target is None:
            continue
        frame_like = target.hull_fill <= cfg.frame_fill_max
        candidates.append(((frame_like, bool(target.edges), target.colour_px), target))
    if not candidates:
        return None
    best = max(candidates, key=lambda c: c[0])[1]
    if cfg.merge_bars:
        bars = [t for _, t in candidates if t.hull_fill > cfg.frame_fill_max]  # all border bars
        image_wh = (w_px, h_px) if full is None else (w_px * full.k, h_px * full.k)
        best = _merge_bars(best, bars, cfg.bar_overlap_min, image_wh)
    return best


def _candidate(
    sub: NDArray[np.uint8],
    roi: tuple[int, int, int, int],
    image_wh: tuple[int, int],
    cfg: FrameTargetConfig,
    seen: set[tuple[float, float, float, float]],
) -> tuple[FrameTarget | None, bool]:
    """The largest outline in the mask ``sub`` of the region ``roi`` (x0, y0, x1, y1) of an
    image ``image_wh`` in size, if it can be the frame (see FrameTargetConfig), in the
    image's pixels; None when it cannot or its box is in ``seen`` (which it joins). The
    flag: a solid outline within a pixel of the border was rejected (worth a second look
    at full resolution, where a search at a smaller size found it).
    """
    x0, y0 = roi[0], roi[1]
    contours, _ = cv2.findContours(sub, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None, False
    outline = max(contours, key=cv2.contourArea)
    rx, ry, rw, rh = cv2.boundingRect(outline)
    key = (float(x0 + rx), float(y0 + ry), float(x0 + rx + rw), float(y0 + ry + rh))
    if key in seen:
        return None, False
    seen.add(key)
    colour_px = int(cv2.countNonZero(sub[ry : ry + rh, rx : rx + rw]))
    hull_area = max(float(cv2.contourArea(cv2.convexHull(outline))), 1.0)
    hull_fill = colour_px / hull_area
    frame_like = hull_fill <= cfg.frame_fill_max
    w_px, h_px = image_wh
    on_border = key[0] <= 0.0 or key[1] <= 0.0 or key[2] >= w_px or key[3] >= h_px
    near_border = key[0] <= 1.0 or key[1] <= 1.0 or key[2] >= w_px - 1 or key[3] >= h_px - 1
    solid_worth = not frame_like and near_border  # only a bar on the border can be the frame
    if colour_px < cfg.min_area_px:
        return None, solid_worth
    # mean thickness 2 A / P: a bar's width, also for an L-shaped corner of bars
    thickness_px = 2.0 * colour_px / max(cv2.arcLength(outline, True), 1.0)
    # a solid rectangle must be thin or long itself; an L of two bars may span more
    short, long_ = sorted((key[2] - key[0], key[3] - key[1]))
    thin = short <= cfg.bar_width_max_px or long_ >= cfg.bar_elongation_min * short
    bar = thickness_px <= cfg.bar_width_max_px and (thin or hull_fill <= cfg.corner_fill_max)
    if not (frame_like or (on_border and bar)):
        return None, solid_worth  # a solid object that is no bar cut by the border: not it
    outline_xy = outline.reshape(-1, 2) + np.array([x0, y0])
    edges = _hough_edges(outline_xy, roi, image_wh, cfg)
    return FrameTarget(BoundingBox(*key), edges, colour_px, hull_fill), False


def _scaled_up(t: FrameTarget, k: int) -> FrameTarget:
    """A candidate found at 1 / ``k`` size in full-resolution pixels: its box's sides k times
    (refined later), its edges through the pixel centres (search pixel i covers
    full-resolution pixels k i .. k i + k - 1, centre k i + (k - 1) / 2), its area k^2 times."""
    c = (k - 1) / 2
    b = t.bbox
    edges = tuple(
        EdgeSegment(e.x0_px * k + c, e.y0_px * k + c, e.x1_px * k + c, e.y1_px * k + c)
        for e in t.edges
    )
    box = BoundingBox(b.x_min_px * k, b.y_min_px * k, b.x_max_px * k, b.y_max_px * k)
    return FrameTarget(box, edges, t.colour_px * k * k, t.hull_fill)


def _full_resolution_candidate(
    full: _FullResolution,
    roi: tuple[int, int, int, int],
    seen: set[tuple[float, float, float, float]],
) -> FrameTarget | None:
    """The candidate of a search region ``roi`` (search pixels) judged at full resolution.

    Where the full-resolution outline reaches a side of the region short of the image's
    border (a thin part the search's mask lost goes on), the region grows by a block
    on that side, as the full-resolution search's coarse blocks would have taken it in.
    """
    h_px, w_px = full.image_bgr.shape[:2]
    k = full.k
    cfg = scaled_config(full.cfg, w_px)
    x0, y0 = roi[0] * k, roi[1] * k
    x1, y1 = min(w_px, roi[2] * k), min(h_px, roi[3] * k)
    while True:
        sub = _opened_region(full.image_bgr, full.cfg, (x0, y0, x1, y1))
        bx, by, bw, bh = cv2.boundingRect(sub)
        if bw == 0:
            break
        left, top = bx == 0 and x0 > 0, by == 0 and y0 > 0
        right, bottom = bx + bw == x1 - x0 and x1 < w_px, by + bh == y1 - y0 and y1 < h_px
        if not (left or top or right or bottom):
            break
        block_px = cfg.block_px
        x0 = max(0, x0 - block_px) if left else x0
        y0 = max(0, y0 - block_px) if top else y0
        x1 = min(w_px, x1 + block_px) if right else x1
        y1 = min(h_px, y1 + block_px) if bottom else y1
    return _candidate(sub, (x0, y0, x1, y1), (w_px, h_px), cfg, seen)[0]


def _border_slivers(
    mask: NDArray[np.uint8],
    image_bgr: NDArray[np.uint8],
    cfg: FrameTargetConfig,
    k: int,
    borders: set[str],
) -> bool:
    """Light in the search mask (1 / ``k`` size, in place) every search pixel along the
    image's border that holds colour of the full-resolution mask, in pieces the search's
    mask has at most half of; True if it lit any.

    A bar on the border under about 2 k px wide (a door's far jamb at the edge of the
    view) is gone from the search's own mask (its opening keeps a bar on the border from
    2 search px up) but is a frame's remnant at full resolution. The full-resolution mask
    of a strip 3 k px wide along each of ``borders`` ("left", "top", "right", "bottom") is
    pooled: a lit pixel lights its search pixel.
    """
    h_px, w_px = image_bgr.shape[:2]
    strip_px = 3 * k
    if h_px < 2 * strip_px or w_px < 2 * strip_px:
        return False
    added = False
    strips = {
        "left": (0, 0, strip_px, h_px),
        "right": (w_px - strip_px, 0, w_px, h_px),
        "top": (0, 0, w_px, strip_px),
        "bottom": (0, h_px - strip_px, w_px, h_px),
    }
    for x0, y0, x1, y1 in (strips[side] for side in sorted(borders)):
        strip = _opened_region(image_bgr, cfg, (x0, y0, x1, y1))
        pooled = cv2.resize(strip, ((x1 - x0) // k, (y1 - y0) // k), interpolation=cv2.INTER_AREA)
        lit = pooled > 0
        view = mask[y0 // k : y1 // k, x0 // k : x1 // k]
        # pooling widens the search's own bars by a pixel at most: nothing new then
        if not np.any(lit & (cv2.dilate(view, _kernel(3)) == 0)):
            continue
        n, labels = cv2.connectedComponents(lit.view(np.uint8), connectivity=8)
        # only pieces the search's mask has at most half of (a sliver whose remnants are
        # too small to be candidates): the rest would merely widen its bars
        total = np.bincount(labels.ravel(), minlength=n)
        known = np.bincount(labels[view > 0], minlength=n)
        new = np.flatnonzero(2 * known[1:] < total[1:]) + 1
        if len(new):
            view[np.isin(labels, new)] = 255
            added = True
    return added


def _refined_box(
    image_bgr: NDArray[np.uint8], coarse: BoundingBox, k: int, cfg: FrameTargetConfig
) -> BoundingBox:
    """The box of the full-resolution colour mask along each side of ``coarse`` (whole
    full-resolution px, from a search at 1 / ``k`` size).

    Each side is looked for in a strip ``2 k`` px either side of the coarse side (the
    search's area averaging and opening move a side by about k px), along the whole
    side: the first (last) lit column or row of the full-resolution mask there. Where
    colour reaches the strip's outer end, the strip moves on outwards (a bar too thin
    for the search's opening, on the border, may reach further). A side whose strip
    holds no colour at full resolution keeps the coarse value.
    """
    h_px, w_px = image_bgr.shape[:2]
    x0, y0 = int(coarse.x_min_px), int(coarse.y_min_px)
    x1, y1 = int(coarse.x_max_px), int(coarse.y_max_px)
    margin_px = 2 * k
    rows = (max(0, y0 - margin_px), min(h_px, y1 + margin_px))
    cols = (max(0, x0 - margin_px), min(w_px, x1 + margin_px))
    return BoundingBox(
        float(_side_px(image_bgr, cfg, x0, rows, 0, -1, margin_px)),
        float(_side_px(image_bgr, cfg, y0, cols, 1, -1, margin_px)),
        float(_side_px(image_bgr, cfg, x1, rows, 0, +1, margin_px)),
        float(_side_px(image_bgr, cfg, y1, cols, 1, +1, margin_px)),
    )


def _side_px(
    image_bgr: NDArray[np.uint8],
    cfg: FrameTargetConfig,
    coarse_px: int,
    across: tuple[int, int],
    axis: int,
    outward: int,
    margin_px: int,
) -> int:
    """One side of the box: ``axis`` 0 a column (x), 1 a row (y); ``outward`` -1 the
    box's minimum side, +1 its maximum; ``across`` the strip's extent along the side,
    ``margin_px`` its half width across it (and the step it moves outwards by)."""
    size_px = image_bgr.shape[1 - axis]
    lo, hi = max(0, coarse_px - margin_px), min(size_px, coarse_px + margin_px)
    side = coarse_px
    while True:
        rect = (lo, across[0], hi, across[1]) if axis == 0 else (across[0], lo, across[1], hi)
        lit = _lit_rect(image_bgr, cfg, rect)
        if lit is None:
            return side
        if outward < 0:
            side = lit[axis]
            if side > lo or lo == 0:
                return side
            lo, hi = max(0, lo - margin_px), lo
        else:
            side = lit[axis + 2]
            if side < hi or hi == size_px:
                return side
            lo, hi = hi, min(size_px, hi + margin_px)


def _opened_region(
    image_bgr: NDArray[np.uint8], cfg: FrameTargetConfig, region: tuple[int, int, int, int]
) -> NDArray[np.uint8]:
    """The colour mask (0/255) of ``region`` (x0, y0, x1, y1, not empty), the full image's.

    The region is thresholded and opened with a halo of the opening's reach (2 (size //
    2) px) where the image goes on, and the crop's own border is the image's where it
    does not (OpenCV's erosion border is "lit"), so each pixel is the one the whole
    image's mask has. OpenCV pays per row: the threshold (per pixel) runs on the crop as
    one row, and a tall crop is opened transposed (the opening's square is symmetric).
    """
    h_px, w_px = image_bgr.shape[:2]
    x0, y0, x1, y1 = region
    reach = 2 * (cfg.morph_kernel_px // 2)
    px0, py0 = max(0, x0 - reach), max(0, y0 - reach)
    px1, py1 = min(w_px, x1 + reach), min(h_px, y1 + reach)
    crop = np.ascontiguousarray(image_bgr[py0:py1, px0:px1])
    ch, cw = crop.shape[:2]
    binary = _in_colour(crop.reshape(1, ch * cw, 3), cfg.colour).reshape(ch, cw)
    k = _kernel(cfg.morph_kernel_px)
    if ch > cw:
        opened = as_uint8(cv2.transpose(cv2.dilate(cv2.erode(cv2.transpose(binary), k), k)))
    else:
        opened = as_uint8(cv2.dilate(cv2.erode(binary, k), k))
    return opened[y0 - py0 : y1 - py0, x0 - px0 : x1 - px0]


def _lit_rect(
    image_bgr: NDArray[np.uint8], cfg: FrameTargetConfig, region: tuple[int, int, int, int]
) -> tuple[int, int, int, int] | None:
    """(x0, y0, x1, y1) of the full image's colour mask's lit pixels inside ``region``
    (x0, y0, x1, y1), or None when none is lit."""
    x0, y0, x1, y1 = region
    if x1 <= x0 or y1 <= y0:
        return None
    bx, by, bw, bh = cv2.boundingRect(_opened_region(image_bgr, cfg, region))
    if bw == 0:
        return None
    return x0 + bx, y0 + by, x0 + bx + bw, y0 + by + bh


def _borders(b: BoundingBox, image_wh: tuple[int, int]) -> set[str]:
    """The image borders a box touches."""
    w_px, h_px = image_wh
    touched = (b.x_min_px <= 0.0, b.y_min_px <= 0.0, b.x_max_px >= w_px, b.y_max_px >= h_px)
    return {side for side, t in zip(("left", "top", "right", "bottom"), touched, strict=True) if t}


def _merge_bars(
    best: FrameTarget, others: list[FrameTarget], overlap_min: float, image_wh: tuple[int, int]
) -> FrameTarget:
    """Join the separate bars of one frame whose joining bar is out of view.

    A door cut at the top shows its two jambs as two bars side by side (one may
    keep a corner of the lintel), and one cut by a side border may show a jamb's
    foot apart; a solid bar in ``others`` that touches the top, left or right
    image border where ``best`` touches it too, and whose rows overlap ``best``'s
    by at least ``overlap_min`` of the shorter one, is taken as the rest of the
    frame and the boxes are united. A frame seen whole is never merged with anything.
    """
    b = best.bbox
    x0, y0, x1, y1 = b.x_min_px, b.y_min_px, b.x_max_px, b.y_max_px
    edges, colour_px = list(best.edges), best.colour_px
    cut = _borders(b, image_wh) - {"bottom"}  # a frame's bottom never joins its pieces
    for t in others:
        o = t.bbox
        if t is best or not (cut & _borders(o, image_wh)):
            continue
        overlap = min(y1, o.y_max_px) - max(y0, o.y_min_px)
        shorter = min(y1 - y0, o.y_max_px - o.y_min_px)
        if shorter > 0 and overlap >= overlap_min * shorter:
            x0, y0 = min(x0, o.x_min_px), min(y0, o.y_min_px)
            x1, y1 = max(x1, o.x_max_px), max(y1, o.y_max_px)
            edges.extend(t.edges)
            colour_px += t.colour_px
    return FrameTarget(BoundingBox(x0, y0, x1, y1), tuple(edges), colour_px, best.hull_fill)
