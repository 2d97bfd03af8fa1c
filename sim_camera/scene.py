"""Scene geometry: floor, walls with framed openings, obstacles, sky; loaded from TOML.

Everything solid is a union of axis-aligned boxes in the world NED frame
(metres from the takeoff point). Scene files speak in heights above the floor
(``height_m``, ``bottom_height_m``) and north/east offsets; they are converted
to NED once, here. The floor is the infinite plane down = 0.

An opening of ``width_m`` x ``height_m`` is the CLEAR aperture; its frame
(``frame_width_m`` wide, as thick as the wall, flush with both wall faces)
surrounds it, so the hole cut in the wall is the aperture grown by the frame
width on each side (not below a door, which has no sill).

Randomised scenes: each ``[[randomise]]`` entry draws its ``field`` (a path
such as ``walls[0].opening.centre_east_m``) uniformly from ``uniform = [lo,
hi]``, in file order, from ``numpy.random.default_rng(seed)``; without a seed
the file's nominal values stand.
"""

import math
import numbers
import re
import tomllib
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from aircraft.frames import Ned
from sim_camera.errors import SceneError

# The vehicle's collision box (spec: M100 class), forward x right x down, metres.
VEHICLE_BOX_FRD_M = (1.0, 1.0, 0.35)

SKY_LABEL = 0
FLOOR_LABEL = 1


class SceneTask(Enum):
    """The task a scene is built for (its file's ``task``).

    The names are those of ``pfcbg.states.Task``; sim_camera does not import the task
    contract, the layers above map one to the other (``mission.scenes``).
    """

    WINDOW = "window"
    DOOR = "door"
    OBSTACLE = "obstacle"


class ObjectKind(Enum):
    FLOOR = "floor"
    WALL = "wall"
    WINDOW_FRAME = "window"
    DOOR_FRAME = "door"
    BOX = "box"
    POLE = "pole"


@dataclass(frozen=True)
class Box:
    """An axis-aligned box: ``lo_ned_m`` <= x <= ``hi_ned_m`` component-wise."""

    lo_ned_m: Ned
    hi_ned_m: Ned


@dataclass(frozen=True)
class Stripes:
    """A texture of vertical stripes of random widths (seeded by the object's name)."""

    min_width_m: float
    max_width_m: float
    contrast: float  # stripes are the base colour times (1 - contrast)


@dataclass(frozen=True)
class SceneObject:
    name: str
    kind: ObjectKind
    label: int
    colour_bgr: tuple[int, int, int]
    boxes: tuple[Box, ...]
    pattern: Stripes | None = None
    source: str = ""  # the scene-file table it came from, e.g. "walls[0].opening"


@dataclass(frozen=True)
class Opening:
    """The clear aperture of a framed opening (what the vehicle flies through)."""

    frame_name: str
    kind: ObjectKind  # WINDOW_FRAME or DOOR_FRAME
    south_face_north_m: float
    thickness_m: float
    centre_east_m: float
    bottom_height_m: float
    width_m: float
    height_m: float

    @property
    def centre_height_m(self) -> float:
        return self.bottom_height_m + self.height_m / 2.0


@dataclass(frozen=True)
class Floor:
    colour_bgr: tuple[int, int, int]
    line_colour_bgr: tuple[int, int, int]
    tile_m: float  # grid line spacing
    grid_radius_m: float  # grid lines are drawn within this distance of the camera


@dataclass(frozen=True)
class Bounds:
    """The box the vehicle must stay in (else the episode is ``lost``)."""

    north_min_m: float
    north_max_m: float
    east_min_m: float
    east_max_m: float
    altitude_max_m: float

    def contains(self, pos_ned_m: Ned) -> bool:
        n, e, d = pos_ned_m
        return (
            self.north_min_m <= n <= self.north_max_m
            and self.east_min_m <= e <= self.east_max_m
            and -d <= self.altitude_max_m
        )


@dataclass(frozen=True)
class Scene:
    name: str
    task: SceneTask | None
    objects: tuple[SceneObject, ...]  # solids, label order (labels 2, 3, ...)
    target_name: str
    decision_alt_m: float
    bounds: Bounds
    sky_colour_bgr: tuple[int, int, int]
    floor: Floor
    light_dir_ned: tuple[float, float, float]  # unit vector pointing TOWARD the light
    ambient: float  # shade = ambient + (1 - ambient) * max(0, n . light)
    openings: tuple[Opening, ...] = ()
    seed: int | None = None

    def opening(self, frame_name: str | None = None) -> Opening:
        """The opening framed by ``frame_name`` (default: the target's)."""
        name = self.target_name if frame_name is None else frame_name
        for o in self.openings:
            if o.frame_name == name:
                return o
        raise SceneError(f"no opening framed by {name!r} in scene {self.name!r}")

    def object(self, name: str) -> SceneObject:
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise SceneError(f"no object named {name!r} in scene {self.name!r}")

    @property
    def target(self) -> SceneObject:
        return self.object(self.target_name)

    @property
    def obstacles(self) -> tuple[SceneObject, ...]:
        return tuple(o for o in self.objects if o.kind in (ObjectKind.BOX, ObjectKind.POLE))

    @property
    def label_names(self) -> Mapping[int, str]:
        names = {SKY_LABEL: "sky", FLOOR_LABEL: "floor"}
        names.update({o.label: o.name for o in self.objects})
        return names

    def label_of(self, name: str) -> int:
        if name == "sky":
            return SKY_LABEL
        if name == "floor":
            return FLOOR_LABEL
        return self.object(name).label

    def first_collision(
        self, pos_ned_m: Ned, yaw_rad: float, include_floor: bool = True
    ) -> str | None:
        """The name of the first object the vehicle's collision box touches, else None.

        The box (``VEHICLE_BOX_FRD_M``) is centred on ``pos_ned_m`` and turned by
        ``yaw_rad`` (roll and pitch ignored). Touching (zero gap) counts. The
        floor is "floor"; pass ``include_floor=False`` while standing on it.
        """
        n, e, d = (float(v) for v in pos_ned_m)
        yaw = float(yaw_rad)
        if not all(math.isfinite(v) for v in (n, e, d, yaw)):
            raise SceneError(f"first_collision: pose must be finite, got {pos_ned_m}, {yaw_rad}")
        half_f, half_r, half_d = (v / 2.0 for v in VEHICLE_BOX_FRD_M)
        c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
        ext_n = c * half_f + s * half_r  # the yawed rectangle's half extents on world axes
        ext_e = s * half_f + c * half_r
        fwd = (math.cos(yaw), math.sin(yaw))
        right = (-math.sin(yaw), math.cos(yaw))
        for obj in self.objects:
            for box in obj.boxes:
                lo, hi = box.lo_ned_m, box.hi_ned_m
                if d + half_d < lo.down or d - half_d > hi.down:
                    continue
                if n + ext_n < lo.north or n - ext_n > hi.north:
                    continue
                if e + ext_e < lo.east or e - ext_e > hi.east:
                    continue
                # separating axes of the yawed rectangle (its forward and right axes)
                bc_n, bc_e = (lo.north + hi.north) / 2 - n, (lo.east + hi.east) / 2 - e
                bh_n, bh_e = (hi.north - lo.north) / 2, (hi.east - lo.east) / 2
                separated = False
                for axis, half in ((fwd, half_f), (right, half_r)):
                    dist = abs(bc_n * axis[0] + bc_e * axis[1])
                    reach = bh_n * abs(axis[0]) + bh_e * abs(axis[1])
                    if dist > half + reach:
                        separated = True
                        break
                if not separated:
                    return obj.name
        if include_floor and d + half_d >= 0.0:
            return "floor"
        return None


# ---------------------------------------------------------------- loading


_PATH_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?")


def _fail(path: str, message: str) -> SceneError:
    return SceneError(f"{path}: {message}")


class _Table:
    """Typed access to one TOML table; every error names the full field path."""

    def __init__(self, data: Any, path: str) -> None:
        if not isinstance(data, dict):
            raise _fail(path or "<top>", f"must be a table, got {type(data).__name__}")
        self.data = data
        self.path = path
        self.used: set[str] = set()

    def _p(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str) -> Any:
        if key not in self.data:
            raise _fail(self._p(key), "missing")
        self.used.add(key)
        return self.data[key]

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        positive: bool = False,
        min_value: float | None = None,
    ) -> float:
        value = default if key not in self.data and default is not None else self.raw(key)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise _fail(self._p(key), f"must be a number, got {type(value).__name__} {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise _fail(self._p(key), f"must be finite, got {value}")
        if positive and value <= 0.0:
            raise _fail(self._p(key), f"must be positive, got {value}")
        if min_value is not None and value < min_value:
            raise _fail(self._p(key), f"must be at least {min_value}, got {value}")
        return value

    def string(self, key: str, default: str | None = None) -> str:
        if key not in self.data and default is not None:
            return default
        value = self.raw(key)
        if not isinstance(value, str) or not value:
            raise _fail(self._p(key), f"must be a non-empty string, got {value!r}")
        return value

    def colour(self, key: str) -> tuple[int, int, int]:
        value = self.raw(key)
        ok = (
            isinstance(value, list)
            and len(value) == 3
            and all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 255 for v in value)
        )
        if not ok:
            raise _fail(self._p(key), f"must be three integers 0..255 (B, G, R), got {value!r}")
        return (value[0], value[1], value[2])

    def vector3(self, key: str) -> tuple[float, float, float]:
        value = self.raw(key)
        ok = isinstance(value, list) and len(value) == 3
        ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        if not ok or not all(math.isfinite(float(v)) for v in value):
            raise _fail(self._p(key), f"must be three finite numbers, got {value!r}")
        return (float(value[0]), float(value[1]), float(value[2]))

    def table(self, key: str) -> "_Table":
        return _Table(self.raw(key), self._p(key))

    def tables(self, key: str) -> list["_Table"]:
        if key not in self.data:
            return []
        value = self.raw(key)
        if not isinstance(value, list):
            raise _fail(self._p(key), "must be an array of tables")
        return [_Table(v, f"{self._p(key)}[{i}]") for i, v in enumerate(value)]

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise _fail(self._p(unknown[0]), "unknown key")


def _box(north: tuple[float, float], east: tuple[float, float], height: tuple[float, float]) -> Box:
    return Box(Ned(north[0], east[0], -height[1]), Ned(north[1], east[1], -height[0]))


def _nonempty(box: Box) -> bool:
    lo, hi = box.lo_ned_m, box.hi_ned_m
    return hi.north > lo.north and hi.east > lo.east and hi.down > lo.down


def _pattern(t: _Table, key: str) -> Stripes | None:
    if not t.has(key):
        return None
    p = t.table(key)
    lo = p.number("min_width_m", positive=True)
    hi = p.number("max_width_m", positive=True)
    if hi < lo:
        raise _fail(p._p("max_width_m"), f"must be at least min_width_m ({lo}), got {hi}")
    contrast = p.number("contrast")
    if not 0.0 <= contrast <= 1.0:
        raise _fail(p._p("contrast"), f"must be in [0, 1], got {contrast}")
    p.done()
    return Stripes(lo, hi, contrast)


def _wall(t: _Table, label: int) -> tuple[list[SceneObject], Opening | None]:
    name = t.string("name")
    north0 = t.number("south_face_north_m")
    thick = t.number("thickness_m", positive=True)
    east_min = t.number("east_min_m")
    east_max = t.number("east_max_m")
    if east_max <= east_min:
        raise _fail(t._p("east_max_m"), f"must exceed east_min_m ({east_min}), got {east_max}")
    height = t.number("height_m", positive=True)
    colour = t.colour("colour_bgr")
    pattern = _pattern(t, "pattern")
    north = (north0, north0 + thick)
    if not t.has("opening"):
        t.done()
        box = _box(north, (east_min, east_max), (0.0, height))
        return [SceneObject(name, ObjectKind.WALL, label, colour, (box,), pattern, t.path)], None
    o = t.table("opening")
    kind_s = o.string("kind")
    if kind_s not in ("window", "door"):
        raise _fail(o._p("kind"), f"must be 'window' or 'door', got {kind_s!r}")
    door = kind_s == "door"
    frame_name = o.string("name")
    if frame_name == name:
        raise _fail(o._p("name"), f"must differ from the wall's name {name!r}")
    c_e = o.number("centre_east_m")
    w = o.number("width_m", positive=True)
    h = o.number("height_m", positive=True)
    f = o.number("frame_width_m", positive=True)
    bottom = 0.0 if door else o.number("bottom_height_m", min_value=0.0)
    frame_colour = o.colour("frame_colour_bgr")
    frame_pattern = _pattern(o, "frame_pattern")
    o.done()
    t.done()
    e0, e1 = c_e - w / 2, c_e + w / 2
    h0, h1 = bottom, bottom + h
    hole_e0, hole_e1 = e0 - f, e1 + f  # the hole: aperture plus frame
    hole_h0 = 0.0 if door else h0 - f
    hole_h1 = h1 + f
    if hole_e0 < east_min or hole_e1 > east_max:
        raise _fail(
            o._p("width_m"),
            f"the opening with its frame spans east {hole_e0:.3f}..{hole_e1:.3f} m, "
            f"outside its wall ({east_min}..{east_max} m)",
        )
    if hole_h1 > height:
        raise _fail(
            o._p("height_m"),
            f"the opening with its frame reaches {hole_h1:.3f} m, above its wall ({height} m)",
        )
    if hole_h0 < 0.0:
        raise _fail(
            o._p("bottom_height_m"),
            f"the frame's sill would reach below the floor ({hole_h0:.3f} m); "
            f"must be at least frame_width_m ({f})",
        )
    wall_boxes = [
        _box(north, (east_min, hole_e0), (0.0, height)),
        _box(north, (hole_e1, east_max), (0.0, height)),
        _box(north, (hole_e0, hole_e1), (0.0, hole_h0)),
        _box(north, (hole_e0, hole_e1), (hole_h1, height)),
    ]
    frame_boxes = [
        _box(north, (hole_e0, e0), (hole_h0, hole_h1)),
        _box(north, (e1, hole_e1), (hole_h0, hole_h1)),
        _box(north, (e0, e1), (h1, hole_h1)),
    ]
    if not door:
        frame_boxes.append(_box(north, (e0, e1), (hole_h0, h0)))
    wall = SceneObject(
        name,
        ObjectKind.WALL,
        label,
        colour,
        tuple(b for b in wall_boxes if _nonempty(b)),
        pattern,
        t.path,
    )
    frame = SceneObject(
        frame_name,
        ObjectKind.DOOR_FRAME if door else ObjectKind.WINDOW_FRAME,
        label + 1,
        frame_colour,
        tuple(frame_boxes),
        frame_pattern,
        o.path,
    )
    opening = Opening(frame_name, frame.kind, north0, thick, c_e, bottom, w, h)
    return [wall, frame], opening


def _obstacle(t: _Table, label: int) -> SceneObject:
    name = t.string("name")
    kind_s = t.string("kind")
    if kind_s not in ("box", "pole"):
        raise _fail(t._p("kind"), f"must be 'box' or 'pole', got {kind_s!r}")
    north0 = t.number("south_face_north_m")
    c_e = t.number("centre_east_m")
    w = t.number("width_m", positive=True)
    length = w if kind_s == "pole" else t.number("length_m", positive=True)
    bottom = t.number("bottom_height_m", min_value=0.0)
    h = t.number("height_m", positive=True)
    colour = t.colour("colour_bgr")
    pattern = _pattern(t, "pattern")
    t.done()
    box = _box((north0, north0 + length), (c_e - w / 2, c_e + w / 2), (bottom, bottom + h))
    kind = ObjectKind.POLE if kind_s == "pole" else ObjectKind.BOX
    return SceneObject(name, kind, label, colour, (box,), pattern, t.path)


def _set_path(data: dict[str, Any], path: str, value: float, where: str) -> None:  # TOML tables
    node: Any = data
    parts = path.split(".")
    for k, part in enumerate(parts):
        m = _PATH_PART.fullmatch(part)
        if m is None:
            raise _fail(where, f"malformed field path {path!r}")
        key, index = m.group(1), m.group(2)
        last = k == len(parts) - 1
        if not isinstance(node, dict) or key not in node:
            raise _fail(where, f"field {path!r} does not exist")
        if index is not None:
            seq = node[key]
            if not isinstance(seq, list) or int(index) >= len(seq):
                raise _fail(where, f"field {path!r} does not exist")
            if last:
                raise _fail(where, f"field {path!r} must name a number, not a table")
            node = seq[int(index)]
        elif last:
            old = node[key]
            if isinstance(old, bool) or not isinstance(old, int | float):
                raise _fail(where, f"field {path!r} must name a number, got {old!r}")
            node[key] = value
        else:
            node = node[key]


def _randomise(top: _Table, seed: int | None) -> None:
    entries = top.tables("randomise")
    rng = np.random.default_rng(seed) if seed is not None else None
    for r in entries:
        field_path = r.string("field")
        spec = r.raw("uniform")
        ok = isinstance(spec, list) and len(spec) == 2
        ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in spec)
        if not ok or not all(math.isfinite(float(v)) for v in spec) or spec[1] < spec[0]:
            raise _fail(r._p("uniform"), f"must be [lo, hi] with finite lo <= hi, got {spec!r}")
        r.done()
        if rng is not None:
            _set_path(top.data, field_path, float(rng.uniform(spec[0], spec[1])), r.path)
        else:  # still check the path names a number
            node_copy = _deep_copy(top.data)
            _set_path(node_copy, field_path, 0.0, r.path)


def _deep_copy(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _deep_copy(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_deep_copy(v) for v in x]
    return x


def _check_overlaps(objects: list[SceneObject]) -> None:
    flat = [(o, b) for o in objects for b in o.boxes]
    for i in range(len(flat)):
        oi, bi = flat[i]
        for j in range(i + 1, len(flat)):
            oj, bj = flat[j]
            if oi is oj:
                continue
            if all(
                bi.lo_ned_m[a] < bj.hi_ned_m[a] and bj.lo_ned_m[a] < bi.hi_ned_m[a]
                for a in range(3)
            ):
                raise SceneError(f"{oj.source}: {oj.name!r} overlaps {oi.name!r} ({oi.source})")


def parse_scene(text: str, seed: int | None = None, source: str = "<string>") -> Scene:
    """Build a scene from TOML text; ``seed`` draws the ``[[randomise]]`` fields."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{source}: not valid TOML: {exc}") from exc
    if seed is not None and (
        isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0
    ):
        raise SceneError(f"seed: must be a non-negative integer, got {seed!r}")
    seed = None if seed is None else int(seed)
    top = _Table(data, "")
    _randomise(top, seed)
    name = top.string("name")
    task_s = top.string("task", default="none")
    task = None
    if task_s != "none":
        try:
            task = SceneTask(task_s)
        except ValueError:
            raise _fail(
                "task", f"must be one of {[t.value for t in SceneTask]}, got {task_s!r}"
            ) from None
    decision_alt = top.number("decision_altitude_m", positive=True)
    light = top.vector3("light_direction_ned")
    norm = math.sqrt(sum(v * v for v in light))
    if norm == 0.0:
        raise _fail("light_direction_ned", "must not be the zero vector")
    ambient = top.number("ambient")
    if not 0.0 <= ambient <= 1.0:
        raise _fail("ambient", f"must be in [0, 1], got {ambient}")
    b = top.table("bounds")
    bounds = Bounds(
        b.number("north_min_m"),
        b.number("north_max_m"),
        b.number("east_min_m"),
        b.number("east_max_m"),
        b.number("altitude_max_m", positive=True),
    )
    if bounds.north_max_m <= bounds.north_min_m:
        raise _fail("bounds.north_max_m", "must exceed bounds.north_min_m")
    if bounds.east_max_m <= bounds.east_min_m:
        raise _fail("bounds.east_max_m", "must exceed bounds.east_min_m")
    b.done()
    s = top.table("sky")
    sky = s.colour("colour_bgr")
    s.done()
    fl = top.table("floor")
    floor = Floor(
        fl.colour("colour_bgr"),
        fl.colour("line_colour_bgr"),
        fl.number("tile_m", positive=True),
        fl.number("grid_radius_m", positive=True),
    )
    fl.done()
    objects: list[SceneObject] = []
    label = FLOOR_LABEL + 1
    openings: list[Opening] = []
    for wt in top.tables("walls"):
        made, opening = _wall(wt, label)
        objects.extend(made)
        label += len(made)
        if opening is not None:
            openings.append(opening)
    for ot in top.tables("obstacles"):
        objects.append(_obstacle(ot, label))
        label += 1
    seen: dict[str, str] = {}
    for o in objects:
        if o.name in ("sky", "floor") or o.name in seen:
            raise _fail(f"{o.source}.name", f"name {o.name!r} is used twice (or reserved)")
        seen[o.name] = o.source
    target = top.string("target")
    if target not in seen:
        raise _fail("target", f"names no object of the scene: {target!r} (have {sorted(seen)})")
    top.done()
    _check_overlaps(objects)
    return Scene(
        name=name,
        task=task,
        objects=tuple(objects),
        target_name=target,
        decision_alt_m=decision_alt,
        bounds=bounds,
        sky_colour_bgr=sky,
        floor=floor,
        light_dir_ned=(light[0] / norm, light[1] / norm, light[2] / norm),
        ambient=ambient,
        openings=tuple(openings),
        seed=seed,
    )


def load_scene(path: str | Path, seed: int | None = None) -> Scene:
    """Load a scene file (TOML); ``seed`` draws its ``[[randomise]]`` fields."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{p}: cannot read the scene file: {exc}") from exc
    return parse_scene(text, seed=seed, source=str(p))


def default_scene_text(task: SceneTask) -> str:
    """The TOML text of the default scene of ``task``."""
    if not isinstance(task, SceneTask):
        raise SceneError(f"task: must be a sim_camera.scene.SceneTask, got {task!r}")
    return resources.files("sim_camera").joinpath(f"scenes/{task.value}.toml").read_text("utf-8")


def default_scene(task: SceneTask, seed: int) -> Scene:
    """The spec's default scene of ``task`` (tasks.md, "Default scenes"), randomised by ``seed``."""
    return parse_scene(default_scene_text(task), seed=seed, source=f"scenes/{task.value}.toml")


def stripe_seed(name: str) -> int:
    """A stable seed for an object's texture (the same object looks the same in every run)."""
    return zlib.crc32(name.encode("utf-8"))
