"""The geometric ground truth as the task contract's measures (pfcbg.measures).

``sim_camera.ground_truth`` answers in geometric terms (a visible box, the nearest
obstacle's depth); this turns those answers into ``ImageMeasures`` and
``ObstacleMeasures``, which the pfcbg classifiers and rewards take, for the tests, the
vision agreement harness and the benchmarks. The boxes pass through unchanged, so the
measures are bit-identical to the geometry's numbers.
"""

from collections.abc import Iterable

from pfcbg.measures import BoundingBox, ImageMeasures, ObstacleMeasures, corridor_band_px
from sim_camera.camera import PinholeCamera, StereoRig
from sim_camera.ground_truth import (
    DEPTH_THRESHOLD_M,
    ObstacleView,
    TargetView,
    obstacle_view,
    target_view,
)
from sim_camera.scene import Scene

VEHICLE_HALF_WIDTH_M = 0.5  # spec: the corridor a 1 m wide vehicle sweeps


def image_measures_of(view: TargetView) -> ImageMeasures:
    """The contract's measures of a visible box (``bbox`` None when nothing is visible)."""
    b = view.box
    bbox = None if b is None else BoundingBox(b.x_min_px, b.y_min_px, b.x_max_px, b.y_max_px)
    return ImageMeasures(view.image_w_px, view.image_h_px, bbox)


def obstacle_measures_of(
    view: ObstacleView, half_width_m: float = VEHICLE_HALF_WIDTH_M
) -> ObstacleMeasures:
    """The contract's obstacle measures: the box, its depth and the corridor at that depth."""
    image = image_measures_of(view.view)
    if view.depth_m is None or not image.found:
        return ObstacleMeasures(image, None, None, None)
    c0, c1 = corridor_band_px(view.view.image_w_px, view.fx_px, view.depth_m, half_width_m)
    return ObstacleMeasures(image, view.depth_m, c0, c1)


def target_measures(
    scene: Scene,
    camera: PinholeCamera | StereoRig,
    pos_ned_m: Iterable[float],
    euler_rad: Iterable[float],
    target: str | None = None,
) -> ImageMeasures:
    """The visible bounding box of ``target`` (default: the scene's) from geometry."""
    return image_measures_of(target_view(scene, camera, pos_ned_m, euler_rad, target))


def obstacle_measures(
    scene: Scene,
    rig_or_camera: PinholeCamera | StereoRig,
    pos_ned_m: Iterable[float],
    euler_rad: Iterable[float],
    depth_threshold_m: float = DEPTH_THRESHOLD_M,
    half_width_m: float = VEHICLE_HALF_WIDTH_M,
) -> ObstacleMeasures:
    """The nearest visible obstacle nearer than ``depth_threshold_m`` (left camera of a rig),
    with the corridor ``corridor_band_px`` at its depth."""
    view = obstacle_view(scene, rig_or_camera, pos_ned_m, euler_rad, depth_threshold_m)
    return obstacle_measures_of(view, half_width_m)
