"""Crash-safe save and load of a learner: config, tables, working memory, RNG state.

The file is JSON (UTF-8, indented), human-readable::

    {
      "schema": "pfcbg-learner", "schema_version": 1,
      "learner": "pfcbg", "task": "window", "seed": 0,
      "config": {"alpha": 0.001, ..., "signal": "continuous"},
      "working_memory": {"basic": -300.0, "continuous": -312.5} | null,
      "state_tables": {"V": {"WindowState.S1": -2.5, ...}},
      "action_tables": {"P": {"WindowState.S1": {"left": 0.31, "up": -0.2}, ...}},
      "rng_state": {"version": 3, "internal": "<625 integers>", "gauss_next": null},
      "checksum": "sha256:<hex of the canonical JSON of everything above>"
    }

States are written as ``<Enum>.<member>`` for the task enums of ``pfcbg.states``,
``str:<text>`` or ``int:<n>``; actions by their value. Floats round-trip exactly
(JSON writes ``repr``). The checksum catches a file damaged into valid JSON; a
hand-edited file must have it recomputed (``document_checksum``).

Saving is atomic: the text goes to a temporary file in the same folder, which is
flushed and fsynced, renamed over the target (``os.replace``), and the folder is
fsynced; a process killed at any moment leaves the old file or the new one.
A killed save may leave a ``.<name>.*.tmp`` file beside the target; it is never
read and may be deleted. Loading never modifies the file; anything wrong with it
raises PersistenceError naming the file and the problem.
"""

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import tempfile
from collections.abc import Callable, Hashable, Mapping
from enum import Enum
from pathlib import Path
from typing import Any, NoReturn

from pfcbg.actions import Action
from pfcbg.errors import PersistenceError, PfcbgError
from pfcbg.learner import Learner
from pfcbg.registry import LearnerConfig, default_config, make_learner
from pfcbg.rewards import Reward
from pfcbg.states import DoorState, ObstacleState, Task, WindowState

SCHEMA = "pfcbg-learner"
SCHEMA_VERSION = 1
_STATE_ENUMS: dict[str, type[Enum]] = {
    "WindowState": WindowState,
    "DoorState": DoorState,
    "ObstacleState": ObstacleState,
}
_KEYS = (
    "schema",
    "schema_version",
    "learner",
    "task",
    "seed",
    "config",
    "working_memory",
    "state_tables",
    "action_tables",
    "rng_state",
    "checksum",
)


class _Unset(Enum):
    """The default of ``load_learner``'s task: no check (None means "a learner without task")."""

    UNSET = "unset"


_UNSET = _Unset.UNSET


class _Bad(Exception):
    """A problem in a document (turned into PersistenceError with the file's name)."""


# ---- encoding -------------------------------------------------------------------------


def encode_state(state: Hashable) -> str:
    for cls_name, cls in _STATE_ENUMS.items():
        if isinstance(state, cls):
            return f"{cls_name}.{state.name}"
    if isinstance(state, str):
        return f"str:{state}"
    if isinstance(state, int) and not isinstance(state, bool):
        return f"int:{state}"
    raise PersistenceError(
        f"cannot save state {state!r}: only the task enums, str and int states are saved"
    )


def decode_state(text: object) -> Hashable:
    if not isinstance(text, str):
        raise _Bad(f"a state key must be a string, got {text!r}")
    if text.startswith("str:"):
        return text[4:]
    if text.startswith("int:"):
        try:
            return int(text[4:])
        except ValueError:
            raise _Bad(f"bad int state {text!r}") from None
    cls_name, _, member = text.partition(".")
    cls = _STATE_ENUMS.get(cls_name)
    if cls is None or member not in cls.__members__:
        raise _Bad(f"unknown state {text!r}")
    return cls[member]


def _encode_config(config: LearnerConfig) -> dict[str, object]:
    out: dict[str, object] = {}
    for f in dataclasses.fields(config):
        v = getattr(config, f.name)
        out[f.name] = v.value if isinstance(v, Enum) else v
    return out


def _decode_config(name: str, data: object) -> LearnerConfig:
    template = default_config(name)
    if not isinstance(data, dict):
        raise _Bad("config must be an object")
    names = [f.name for f in dataclasses.fields(template)]
    if set(data) != set(names):
        raise _Bad(f"config of {name} must have exactly the fields {names}, got {sorted(data)}")
    # JSON values, checked against the template's field types here and by the config itself
    kwargs: dict[str, Any] = {}
    for n in names:
        t, v = getattr(template, n), data[n]
        if isinstance(t, Enum):
            try:
                v = type(t)(v)
            except ValueError:
                raise _Bad(f"config.{n}: {v!r} is not a {type(t).__name__}") from None
        elif isinstance(t, bool):
            if not isinstance(v, bool):
                raise _Bad(f"config.{n} must be a bool, got {v!r}")
        elif isinstance(t, float):
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise _Bad(f"config.{n} must be a number, got {v!r}")
            v = float(v)
        kwargs[n] = v
    try:
        return type(template)(**kwargs)
    except PfcbgError as e:
        raise _Bad(f"invalid config: {e}") from None


def _finite(v: object, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise _Bad(f"{where} must be a finite number, got {v!r}")
    return float(v)


def document_checksum(doc: Mapping[str, object]) -> str:
    body = {k: v for k, v in doc.items() if k != "checksum"}
    canon = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return "sha256:" + hashlib.sha256(canon.encode("utf-8")).hexdigest()


def learner_to_document(learner: Learner[LearnerConfig]) -> dict[str, object]:
    """The JSON-able document of ``learner`` (see the module doc)."""
    state_tables, action_tables = learner.tables()
    version, internal, gauss = learner.rng_state()
    mem = learner.working_memory
    doc: dict[str, object] = {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "learner": learner.name,
        "task": None if learner.task is None else learner.task.value,
        "seed": learner.seed,
        "config": _encode_config(learner.config),
        "working_memory": None
        if mem is None
        else {"basic": mem.basic, "continuous": mem.continuous},
        "state_tables": {
            n: {encode_state(s): v for s, v in t.items()} for n, t in state_tables.items()
        },
        "action_tables": {
            n: {encode_state(s): {a.value: v for a, v in row.items()} for s, row in t.items()}
            for n, t in action_tables.items()
        },
        "rng_state": {
            "version": version,
            "internal": " ".join(str(i) for i in internal),
            "gauss_next": gauss,
        },
    }
    doc["checksum"] = document_checksum(doc)
    return doc


def learner_from_document(doc: object) -> Learner[LearnerConfig]:
    """Rebuild a learner from its document; raises PersistenceError on any problem."""
    try:
        return _from_document(doc)
    except _Bad as e:
        raise PersistenceError(str(e)) from None


def _from_document(doc: object) -> Learner[LearnerConfig]:
    if not isinstance(doc, dict):
        raise _Bad("the document is not a JSON object")
    if doc.get("schema") != SCHEMA:
        raise _Bad(f"not a learner file (schema {doc.get('schema')!r}, expected {SCHEMA!r})")
    if doc.get("schema_version") != SCHEMA_VERSION:
        raise _Bad(
            f"schema version {doc.get('schema_version')!r} is not the supported {SCHEMA_VERSION}"
        )
    if set(doc) != set(_KEYS):
        raise _Bad(f"fields must be {list(_KEYS)}, got {list(doc)}")
    if doc["checksum"] != document_checksum(doc):
        raise _Bad("checksum mismatch: the file is damaged or was edited")
    name = doc["learner"]
    if not isinstance(name, str):
        raise _Bad(f"learner name must be a string, got {name!r}")
    try:
        default_config(name)
    except PfcbgError as e:
        raise _Bad(str(e)) from None
    task = doc["task"]
    if task is not None:
        try:
            task = Task(task)
        except ValueError:
            raise _Bad(f"unknown task {task!r}") from None
    seed = doc["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise _Bad(f"seed must be an integer, got {seed!r}")
    learner = make_learner(name, task, seed, _decode_config(name, doc["config"]))

    st_in, at_in = doc["state_tables"], doc["action_tables"]
    if not isinstance(st_in, dict) or not isinstance(at_in, dict):
        raise _Bad("state_tables and action_tables must be objects")
    if set(st_in) != set(learner.state_table_names):
        raise _Bad(f"{name} has state tables {learner.state_table_names}, got {list(st_in)}")
    if set(at_in) != set(learner.action_table_names):
        raise _Bad(f"{name} has action tables {learner.action_table_names}, got {list(at_in)}")
    state_tables: dict[str, dict[Hashable, float]] = {}
    for n, t in st_in.items():
        if not isinstance(t, dict):
            raise _Bad(f"table {n} must be an object")
        state_tables[n] = {decode_state(k): _finite(v, f"{n}[{k}]") for k, v in t.items()}
    action_tables: dict[str, dict[Hashable, dict[Action, float]]] = {}
    for n, t in at_in.items():
        if not isinstance(t, dict):
            raise _Bad(f"table {n} must be an object")
        rows: dict[Hashable, dict[Action, float]] = {}
        for k, row in t.items():
            if not isinstance(row, dict):
                raise _Bad(f"{n}[{k}] must be an object of actions")
            out_row = {}
            for a, v in row.items():
                try:
                    act = Action(a)
                except ValueError:
                    raise _Bad(f"{n}[{k}]: unknown action {a!r}") from None
                out_row[act] = _finite(v, f"{n}[{k}][{a}]")
            rows[decode_state(k)] = out_row
        action_tables[n] = rows
    learner.set_tables(state_tables, action_tables)

    mem = doc["working_memory"]
    if mem is not None:
        if not isinstance(mem, dict) or set(mem) != {"basic", "continuous"}:
            raise _Bad("working_memory must be null or {basic, continuous}")
        try:
            learner.reset_episode(Reward(mem["basic"], mem["continuous"]))
        except PfcbgError as e:
            raise _Bad(f"working_memory: {e}") from None

    rng = doc["rng_state"]
    if not isinstance(rng, dict) or set(rng) != {"version", "internal", "gauss_next"}:
        raise _Bad("rng_state must be {version, internal, gauss_next}")
    try:
        internal = [int(x) for x in str(rng["internal"]).split()]
        gauss = rng["gauss_next"]
        if gauss is not None:
            gauss = _finite(gauss, "rng_state.gauss_next")
        learner.set_rng_state((rng["version"], tuple(internal), gauss))
    except (ValueError, TypeError) as e:
        raise _Bad(f"rng_state is invalid: {e}") from None
    return learner


# ---- files ----------------------------------------------------------------------------


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write_text(
    path: str | os.PathLike[str],
    text: str,
    _before_rename: Callable[[Path], None] | None = None,
) -> None:
    """Write ``text`` to ``path`` atomically (module doc). ``_before_rename`` is a test
    seam called with the temporary file's path once it is written and fsynced."""
    path = Path(path)
    folder = path.parent
    fd, tmp_name = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            os.fchmod(f.fileno(), 0o644)
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        if _before_rename is not None:
            _before_rename(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    _fsync_dir(folder)


def save_learner(
    learner: Learner[LearnerConfig],
    path: str | os.PathLike[str],
    _before_rename: Callable[[Path], None] | None = None,
) -> None:
    """Save ``learner`` to ``path`` atomically; raises PersistenceError if it cannot."""
    text = json.dumps(learner_to_document(learner), indent=2, allow_nan=False) + "\n"
    try:
        atomic_write_text(path, text, _before_rename)
    except OSError as e:
        raise PersistenceError(f"{path}: cannot save: {e}") from e


def _no_constants(token: str) -> NoReturn:
    raise _Bad(f"non-finite number {token} in the file")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise _Bad(f"duplicate key {k!r}")
        out[k] = v
    return out


def load_learner(
    path: str | os.PathLike[str], name: str | None = None, task: Task | _Unset | None = _UNSET
) -> Learner[LearnerConfig]:
    """Load the learner saved at ``path``. ``name`` / ``task``, when given, must match the
    file's. The file is only read; any problem raises PersistenceError naming it."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise PersistenceError(f"{path}: cannot read: {e}") from e
    try:
        text = data.decode("utf-8")
        doc = json.loads(text, parse_constant=_no_constants, object_pairs_hook=_no_duplicates)
    except UnicodeDecodeError:
        raise PersistenceError(f"{path}: corrupt: not UTF-8 text") from None
    except json.JSONDecodeError as e:
        raise PersistenceError(f"{path}: corrupt: not valid JSON ({e})") from None
    except _Bad as e:
        raise PersistenceError(f"{path}: corrupt: {e}") from None
    try:
        learner = _from_document(doc)
    except _Bad as e:
        raise PersistenceError(f"{path}: {e}") from None
    if name is not None and learner.name != name:
        raise PersistenceError(f"{path}: holds learner {learner.name!r}, expected {name!r}")
    if task is not _UNSET and learner.task is not task:
        got = None if learner.task is None else learner.task.value
        want = None if task is None else task.value
        raise PersistenceError(f"{path}: holds a learner for task {got!r}, expected {want!r}")
    return learner
