"""The recognition shared by the window and door tasks: a coloured frame in one BGR image ->
its visible box -> the task's state (spec tasks.md), classified by pfcbg.states."""

import numpy as np

from mission.vision.config import FrameTargetConfig
from mission.vision.frame_target import find_frame_target
from mission.vision.image import check_bgr
from mission.vision.result import VisionResult
from pfcbg.measures import ImageMeasures
from pfcbg.states import (
    DOOR_CATEGORY,
    WINDOW_CATEGORY,
    Task,
    classify_door,
    classify_window,
)

# task -> (classifier of the measures, category of each state)
_CLASSIFIERS = {
    Task.WINDOW: (classify_window, WINDOW_CATEGORY),
    Task.DOOR: (classify_door, DOOR_CATEGORY),
}


def recognise_framed(
    image_bgr: np.ndarray, task: Task, target: FrameTargetConfig, cut_margin_px: float, tau: float
) -> VisionResult:
    image_bgr = check_bgr(image_bgr)
    h_px, w_px = image_bgr.shape[:2]
    found = find_frame_target(image_bgr, target)
    measures = ImageMeasures(
        w_px, h_px, None if found is None else found.bbox, cut_margin_px=cut_margin_px
    )
    classify, categories = _CLASSIFIERS[task]
    state = classify(measures, tau=tau)
    return VisionResult(
        task=task,
        state=state,
        category=categories[state],
        measures=measures,
        found=measures.found,
        edges=() if found is None else found.edges,
    )
