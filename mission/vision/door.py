"""The door task's recognition: coloured door frame -> visible box -> one of 7 states (spec)."""

import numpy as np

from mission.vision.config import DoorConfig
from mission.vision.frame_target import find_frame_target
from mission.vision.image import check_bgr
from mission.vision.result import VisionResult
from pfcbg.measures import ImageMeasures
from pfcbg.states import DOOR_CATEGORY, Task, classify_door

DEFAULT_DOOR_CONFIG = DoorConfig()


def recognise_door(image_bgr: np.ndarray, config: DoorConfig = DEFAULT_DOOR_CONFIG) -> VisionResult:
    """The door state seen in one BGR frame; s13 when no door frame is in view.

    The paper takes the largest contour of the door's colour; here the largest
    *frame-like* (hollow) region wins over a larger solid object of that colour,
    so that a door-coloured distractor does not take the door's place.
    """
    image_bgr = check_bgr(image_bgr)
    h_px, w_px = image_bgr.shape[:2]
    target = find_frame_target(image_bgr, config.target)
    measures = ImageMeasures(
        w_px, h_px, None if target is None else target.bbox, cut_margin_px=config.cut_margin_px
    )
    state = classify_door(measures, tau=config.tau)
    return VisionResult(
        task=Task.DOOR,
        state=state,
        category=DOOR_CATEGORY[state],
        measures=measures,
        found=measures.found,
        edges=() if target is None else target.edges,
    )
