"""The pipelines' output: frozen results whose measures feed pfcbg's rewards unchanged; bad input.

Frames here are drawn with cv2 (exact pixel boxes) or rendered by sim_camera.
"""

import dataclasses

import cv2
import numpy as np
import pytest

from evaluation.vision_agreement import DEFAULT_SPREADS, Harness, Pose, sample_poses
from pfcbg.measures import BoundingBox, ImageMeasures
from pfcbg.rewards import door_reward, obstacle_reward, task_reward, window_reward
from pfcbg.states import Category, ObstacleState, Task, WindowState
from vision.boundary import near_state_boundary
from vision.config import (
    DoorConfig,
    FrameTargetConfig,
    HsvRange,
    ObstacleConfig,
    StereoCalibration,
    WindowConfig,
)
from vision.door import recognise_door
from vision.errors import VisionError
from vision.frame_target import find_frame_target
from vision.obstacle import recognise_obstacle
from vision.window import recognise_window

cv2.setNumThreads(1)

WALL_BGR = (175, 185, 195)
GREEN_BGR = (40, 190, 40)
MAGENTA_BGR = (200, 40, 200)


def drawn_frame(x0: int, y0: int, x1: int, y1: int, bar_px: int, colour=GREEN_BGR) -> np.ndarray:
    """A wall-coloured 640 x 480 image with a hollow frame covering pixels x0..x1-1, y0..y1-1."""
    img = np.empty((480, 640, 3), np.uint8)
    img[:] = WALL_BGR
    cv2.rectangle(img, (x0, y0), (x1 - 1, y1 - 1), colour, thickness=-1)
    cv2.rectangle(
        img, (x0 + bar_px, y0 + bar_px), (x1 - 1 - bar_px, y1 - 1 - bar_px), (120, 90, 60), -1
    )
    return img


def painted(*patches: tuple[slice, slice, tuple[int, int, int]]) -> np.ndarray:
    """A wall-coloured 640 x 480 image with each (rows, columns, BGR) patch painted on it."""
    img = np.empty((480, 640, 3), np.uint8)
    img[:] = WALL_BGR
    for rows, cols, colour in patches:
        img[rows, cols] = colour
    return img


def test_window_box_is_pixel_exact_on_a_drawn_frame() -> None:
    result = recognise_window(drawn_frame(150, 100, 451, 371, 24))
    assert result.found and result.task is Task.WINDOW
    assert result.measures.bbox == BoundingBox(150.0, 100.0, 451.0, 371.0)
    # centre (300.5, 235.5): e_x = -0.030, e_y = -0.009, inside tau -> the goal
    assert result.state is WindowState.S0 and result.category is Category.C4
    # four straight edges, refined to within a pixel of the drawn outline
    assert len(result.edges) >= 4
    xs = sorted(min(e.x0_px, e.x1_px) for e in result.edges if abs(e.x1_px - e.x0_px) < 2)
    assert xs and abs(xs[0] - 150.0) <= 1.0


def test_window_cut_left_and_off_centre_states() -> None:
    # the frame's left bar on the image's left border: cut left only
    assert recognise_window(drawn_frame(0, 100, 200, 371, 24)).state is WindowState.S2
    right = recognise_window(drawn_frame(330, 100, 631, 371, 24))
    assert right.state is WindowState.S10  # e_x > 0 dominates
    assert right.measures.g_right_px == 9.0


def test_no_window_and_solid_green_block_are_s13() -> None:
    blank = np.empty((480, 640, 3), np.uint8)
    blank[:] = WALL_BGR
    assert recognise_window(blank).state is WindowState.S13
    solid = blank.copy()
    cv2.rectangle(solid, (200, 150), (320, 260), GREEN_BGR, -1)  # not a frame: no opening
    assert recognise_window(solid).state is WindowState.S13
    assert not recognise_window(solid).found


def test_result_is_frozen() -> None:
    result = recognise_window(drawn_frame(150, 100, 451, 371, 24))
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.state = WindowState.S1  # type: ignore[misc]


def test_window_and_door_measures_feed_the_rewards_unchanged() -> None:
    h = Harness(Task.WINDOW, scene_seeds=range(3))
    pose = Pose(0, (0.0, 0.4, -2.0), (0.0, 0.0, 0.0))
    seen = h.see(pose)
    truth = h.truth(pose)
    reward = window_reward(seen.measures)
    assert reward == task_reward(Task.WINDOW, seen.measures)
    # the reward of the vision measures is the reward of the geometry to within the
    # box error: Eva/(I_w + I_h) * alpha moves by at most 100 * 4 * 2 px / 1120 px
    assert abs(reward.continuous - window_reward(truth).continuous) <= 1.0
    assert reward.basic == window_reward(truth).basic

    d = Harness(Task.DOOR, scene_seeds=range(3))
    pose = Pose(1, (0.0, 0.0, -1.2), (0.0, 0.0, 0.0))
    seen = d.see(pose)
    assert door_reward(seen.measures).basic == door_reward(d.truth(pose)).basic
    assert abs(door_reward(seen.measures).continuous - door_reward(d.truth(pose)).continuous) <= 1.0


def test_obstacle_measures_feed_the_reward_unchanged() -> None:
    h = Harness(Task.OBSTACLE, scene_seeds=range(2))
    pose = Pose(0, (0.0, 0.2, -1.5), (0.0, 0.0, 0.0))
    seen = h.see(pose)
    truth = h.truth(pose)
    assert seen.found and seen.state in (ObstacleState.LEFT, ObstacleState.RIGHT)
    assert seen.category is None
    r_seen, r_true = obstacle_reward(seen.measures), obstacle_reward(truth)
    assert r_seen.basic == r_true.basic
    assert abs(r_seen.continuous - r_true.continuous) <= 2.0  # max(G_l, G_r) in pixels
    assert abs(seen.measures.depth_m - truth.depth_m) <= 0.25


def test_obstacle_far_to_the_side_is_clear() -> None:
    h = Harness(Task.OBSTACLE, scene_seeds=range(2))
    seen = h.see(Pose(0, (0.0, -1.8, -1.5), (0.0, 0.0, 0.0)))
    assert seen.state is ObstacleState.CLEAR


def test_door_is_found_by_its_colour_not_green() -> None:
    img = drawn_frame(180, 120, 470, 480, 19, colour=MAGENTA_BGR)
    assert recognise_door(img).found
    assert not recognise_window(img).found


@pytest.mark.parametrize(
    "bad",
    [
        None,
        "image",
        np.zeros((480, 640), np.uint8),
        np.zeros((480, 640, 4), np.uint8),
        np.zeros((480, 640, 3), np.float32),
        np.zeros((1, 1, 3), np.uint8),
    ],
    ids=["none", "str", "grey", "bgra", "float", "tiny"],
)
def test_bad_images_are_refused_clearly(bad) -> None:
    with pytest.raises(VisionError):
        recognise_window(bad)
    with pytest.raises(VisionError):
        recognise_door(bad)
    ok = np.zeros((480, 640, 3), np.uint8)
    with pytest.raises(VisionError):
        recognise_obstacle(bad, ok, StereoCalibration(554.0, 0.15))


def test_stereo_pair_of_different_sizes_is_refused() -> None:
    with pytest.raises(VisionError, match="differ"):
        recognise_obstacle(
            np.zeros((480, 640, 3), np.uint8),
            np.zeros((240, 320, 3), np.uint8),
            StereoCalibration(554.0, 0.15),
        )


def test_bad_configs_are_refused_with_the_field_named() -> None:
    with pytest.raises(VisionError, match="hue_min"):
        HsvRange(hue_min=200, hue_max=10)
    with pytest.raises(VisionError, match="block_px"):
        FrameTargetConfig(HsvRange(40, 85), block_px=0)
    with pytest.raises(VisionError, match="num_disparities"):
        ObstacleConfig(num_disparities=20)
    with pytest.raises(VisionError, match="baseline_m"):
        StereoCalibration(554.0, -0.1)
    assert issubclass(VisionError, ValueError)  # the vision package's own error
    assert WindowConfig().tau == 0.06


def test_boundary_set_aside() -> None:
    def m(x0, y0, x1, y1):
        return ImageMeasures(640, 480, BoundingBox(x0, y0, x1, y1))

    assert not near_state_boundary(Task.WINDOW, m(170, 105, 470, 375))  # well inside s0
    assert near_state_boundary(Task.WINDOW, m(1.0, 105, 300, 375))  # 1 px from the border
    assert not near_state_boundary(Task.WINDOW, m(0.0, 105, 300, 375))  # clipped: cut for sure
    # |e_x| = tau exactly: 0.06 * 640 = 38.4 px of centre offset
    assert near_state_boundary(Task.WINDOW, m(208.4, 105, 508.4, 375))
    assert not near_state_boundary(Task.WINDOW, ImageMeasures(640, 480, None))
    with pytest.raises(VisionError):
        near_state_boundary(Task.OBSTACLE, m(0, 0, 10, 10))


def _random_scene_image(rng: np.random.Generator) -> np.ndarray:
    """Noise, flat colours and random target-coloured rectangles and lines: nothing to rely on."""
    kind = rng.integers(4)
    if kind == 0:
        return rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    img = np.empty((480, 640, 3), np.uint8)
    img[:] = rng.integers(0, 256, 3)
    for _ in range(int(rng.integers(1, 12))):
        colour = [GREEN_BGR, MAGENTA_BGR, tuple(int(c) for c in rng.integers(0, 256, 3))][
            int(rng.integers(3))
        ]
        p0 = (int(rng.integers(-100, 740)), int(rng.integers(-100, 580)))
        p1 = (int(rng.integers(-100, 740)), int(rng.integers(-100, 580)))
        if kind == 1:
            cv2.rectangle(img, p0, p1, colour, int(rng.choice([-1, 1, 5, 30])))
        else:
            cv2.line(img, p0, p1, colour, int(rng.integers(1, 40)))
    return img


def test_any_image_gives_a_valid_result_never_a_crash() -> None:
    rng = np.random.default_rng(123)
    calibration = StereoCalibration(554.26, 0.15)
    for _ in range(40):
        left = _random_scene_image(rng)
        right = np.roll(left, -int(rng.integers(0, 40)), axis=1) if rng.random() < 0.5 else left
        for result in (
            recognise_window(left),
            recognise_door(left),
            recognise_obstacle(left, np.ascontiguousarray(right), calibration),
        ):
            m = result.image_measures  # ImageMeasures validates its box on construction
            assert result.found == m.found
            if m.found:
                assert 0.0 <= m.w_px <= 640.0 and 0.0 <= m.h_px <= 480.0


def test_the_half_resolution_search_finds_the_full_resolution_box() -> None:
    """Searching the image averaged down to half size, then refining each side at full
    resolution, gives the box a full-resolution search gives, to the pixel: on rendered
    frames, on drawn frames at odd and even pixels, and on slivers too thin for the
    half-size search's opening."""
    slivers = np.empty((480, 640, 3), np.uint8)
    slivers[:] = WALL_BGR
    for x in (0, 3, 7, 12):  # 1..4 px wide lines at odd and even columns, and on the border
        slivers[:, x : x + 1 + x % 4] = GREEN_BGR
    slivers[479, :] = GREEN_BGR  # a one-row line on the bottom border
    slivers[200:203, 300:640] = GREEN_BGR  # a 3-row bar reaching the right border
    # a bar on the left border whose upper part is 2 px wide: gone from the half-size
    # search's mask, so the top side is found by moving its strip up 60 px
    taper = painted(
        (slice(100, 300), slice(0, 5), GREEN_BGR), (slice(40, 100), slice(0, 2), GREEN_BGR)
    )
    # a door cut at the top whose far jamb shows as 2 px on the right border: the jambs
    # are one door only if that sliver, gone from the half-size mask, is found
    far_jamb = painted(
        (slice(0, 334), slice(380, 400), MAGENTA_BGR),  # the near jamb
        (slice(0, 8), slice(380, 420), MAGENTA_BGR),  # and the lintel's corner
        (slice(0, 40), slice(638, 640), MAGENTA_BGR),  # the far jamb's sliver
    )
    door = find_frame_target(far_jamb, DoorConfig().target)
    assert door is not None and door.bbox == BoundingBox(380.0, 0.0, 640.0, 334.0)
    # the near jamb on the left border, 10 px wide but only 2 px over its top 52 rows: the
    # half-size search sees it from row 52, and only its region grown at full resolution
    # reaches the top, where it joins the far jamb
    thin_top = painted(
        (slice(0, 315), slice(235, 262), MAGENTA_BGR),  # the far jamb
        (slice(52, 318), slice(0, 10), MAGENTA_BGR),  # the near jamb
        (slice(0, 52), slice(0, 2), MAGENTA_BGR),  # and its thin top
    )
    door = find_frame_target(thin_top, DoorConfig().target)
    assert door is not None and door.bbox == BoundingBox(0.0, 0.0, 262.0, 318.0)
    drawn = [
        drawn_frame(x0, y0, x0 + w, y0 + h, bar)
        for x0, y0, w, h, bar in (
            (150, 100, 301, 271, 24),
            (151, 101, 300, 270, 23),
            (0, 33, 97, 200, 11),
        )
    ]
    for task, cfg in ((Task.WINDOW, WindowConfig().target), (Task.DOOR, DoorConfig().target)):
        harness = Harness(task, scene_seeds=range(4))
        poses = sample_poses(harness.scenes, 24, 5, DEFAULT_SPREADS[task])
        rendered = [harness.images(p)[0] for p in poses]
        full = dataclasses.replace(cfg, search_width_min_px=640)  # no downscaled search
        found = 0
        for img in [*rendered, *drawn, slivers, taper, far_jamb, thin_top]:
            half, exact = find_frame_target(img, cfg), find_frame_target(img, full)
            assert (half is None) == (exact is None)
            if half is not None and exact is not None:
                found += 1
                assert half.bbox == exact.bbox
        assert found >= 15


def test_a_cut_frames_corner_is_judged_at_full_resolution() -> None:
    """A window cut down to the corner of its bars (an L on the image's corner), blurred and
    noisy as a real camera's: the half-size image blurs the L's hull fill past a corner's,
    so solid candidates are judged again at full resolution; the result is the full
    resolution search's (the half-size search alone missed 12 of these 40)."""
    cfg = WindowConfig().target
    full = dataclasses.replace(cfg, search_width_min_px=640)
    found = 0
    for seed in range(40):
        rng = np.random.default_rng(seed)
        img = np.empty((480, 640, 3), np.uint8)
        img[:] = WALL_BGR
        bar_h, bar_w = int(rng.integers(14, 30)), int(rng.integers(8, 22))
        w, h = int(rng.integers(40, 60)), int(rng.integers(40, 60))
        img[480 - h : 480 - h + bar_h, 0:w] = GREEN_BGR  # the frame's top bar
        img[480 - h : 480, w - bar_w : w] = GREEN_BGR  # and its right bar
        img = cv2.GaussianBlur(img, (0, 0), 1.5)
        img = np.clip(img.astype(np.int16) + rng.normal(0.0, 12.0, img.shape), 0, 255)
        img = img.astype(np.uint8)
        half, exact = find_frame_target(img, cfg), find_frame_target(img, full)
        assert (half is None) == (exact is None), seed
        if half is not None and exact is not None:
            found += 1
            assert half.bbox == exact.bbox, seed
    assert found >= 30
