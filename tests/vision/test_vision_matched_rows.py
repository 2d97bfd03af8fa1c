"""The stereo matcher leaves out the rows too high to hold anything in the vehicle's path
(vision.obstacle.matched_top_px); what reaches into the path from above is still seen.

A pole hanging from above with its foot just inside the vehicle's box (0.15 m above the
camera; the box's top is 0.175 m), at 2.7 m (just beyond the search's nearest depth,
2.6 m), is the hardest case: the nose-down pitch lifts it highest in the image. Rendered
by sim_camera, run through the real pipeline.
"""

import dataclasses
import math

import cv2
import pytest

from evaluation.vision_agreement import Harness, Pose
from mission.scenes import default_scene_text
from pfcbg.states import ObstacleState, Task, classify_obstacle
from sim_camera.scene import parse_scene
from vision.config import ObstacleConfig, StereoCalibration
from vision.errors import VisionError
from vision.obstacle import DEFAULT_OBSTACLE_CONFIG, matched_top_px, recognise_obstacle

cv2.setNumThreads(1)

FOOT_ABOVE_CAMERA_M = 0.15
DEPTH_M = 2.7
ALTITUDE_M = 1.5  # the default scene's decision altitude


@pytest.fixture(scope="module")
def hanging() -> Harness:
    text = default_scene_text(Task.OBSTACLE)
    assert "bottom_height_m = 0.0" in text
    foot_m = ALTITUDE_M + FOOT_ABOVE_CAMERA_M
    text = text.replace("bottom_height_m = 0.0", f"bottom_height_m = {foot_m}")
    return Harness(Task.OBSTACLE, scenes=[parse_scene(text, seed=0)])


@pytest.mark.parametrize("pitch_deg", [-4.0, 0.0, 4.0])
def test_a_pole_hanging_into_the_path_is_not_clear(hanging: Harness, pitch_deg: float) -> None:
    pole_south_m = 4.0  # the default scene's pole's near face
    pose = Pose(0, (pole_south_m - DEPTH_M, 0.0, -ALTITUDE_M), (0.0, math.radians(pitch_deg), 0.0))
    truth = hanging.truth(pose)
    assert classify_obstacle(truth) is not ObstacleState.CLEAR  # the pole is in the corridor
    left, right = hanging.images(pose)
    seen = recognise_obstacle(left, right, hanging.calibration)
    every_row = recognise_obstacle(
        left,
        right,
        hanging.calibration,
        dataclasses.replace(DEFAULT_OBSTACLE_CONFIG, match_pitch_max_deg=90.0),
    )
    assert seen.state is classify_obstacle(truth) is every_row.state
    tb, vb = truth.image.bbox, seen.measures.image.bbox
    assert tb is not None and vb is not None
    # its side lines are fitted over the matched rows only (54 of them at -4 deg) and taken
    # up to the image top, 122 rows more
    assert abs(vb.x_min_px - tb.x_min_px) <= 4.0 and abs(vb.x_max_px - tb.x_max_px) <= 4.0
    # the pole goes on above the matched rows (from row 122) to the image's top, as the box
    assert tb.y_min_px == 0.0 and vb.y_min_px == 0.0
    assert abs(vb.y_max_px - tb.y_max_px) <= 2.0


def test_the_matched_rows_follow_the_geometry() -> None:
    cal = StereoCalibration(554.26, 0.15)
    top = matched_top_px(480, cal, DEFAULT_OBSTACLE_CONFIG)
    # 0.175 m over 2.6 m, plus 4 deg: row 163.6; less 20 rows of the half-size grid
    assert top == 122
    assert (
        matched_top_px(
            480, cal, dataclasses.replace(DEFAULT_OBSTACLE_CONFIG, match_pitch_max_deg=90.0)
        )
        == 0
    )
    # a longer baseline's search starts farther (5.2 m): the path is seen nearer the axis
    assert matched_top_px(480, StereoCalibration(554.26, 0.3), DEFAULT_OBSTACLE_CONFIG) > top
    with pytest.raises(VisionError):
        ObstacleConfig(match_pitch_max_deg=-1.0)
