"""The window task's recognition: green frame -> visible box -> state s0..s13 (spec tasks.md)."""

import numpy as np

from mission.vision.config import WindowConfig
from mission.vision.frame_target import find_frame_target
from mission.vision.image import check_bgr
from mission.vision.result import VisionResult
from pfcbg.measures import ImageMeasures
from pfcbg.states import WINDOW_CATEGORY, Task, classify_window

DEFAULT_WINDOW_CONFIG = WindowConfig()


def recognise_window(
    image_bgr: np.ndarray, config: WindowConfig = DEFAULT_WINDOW_CONFIG
) -> VisionResult:
    """The window state seen in one BGR frame; s13 when no green frame is in view."""
    image_bgr = check_bgr(image_bgr)
    h_px, w_px = image_bgr.shape[:2]
    target = find_frame_target(image_bgr, config.target)
    measures = ImageMeasures(
        w_px, h_px, None if target is None else target.bbox, cut_margin_px=config.cut_margin_px
    )
    state = classify_window(measures, tau=config.tau)
    return VisionResult(
        task=Task.WINDOW,
        state=state,
        category=WINDOW_CATEGORY[state],
        measures=measures,
        found=measures.found,
        edges=() if target is None else target.edges,
    )
