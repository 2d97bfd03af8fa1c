"""The console commands on bad input (issue 14): one line naming the problem, no traceback;
and the SITL stops at once on SIGINT or SIGTERM while it loads its scene.

Run as a user runs them: processes of their own, from the environment's bin directory.
The timeouts are bounds that cannot flake, not measurements."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.test_scene_limits import largest_scene_text

BIN = Path(sys.executable).parent
FLY = BIN / "pfcbg-fly"
SITL = BIN / "m100-sitl"
REPO = Path(__file__).resolve().parent.parent
TIMEOUT_S = 60.0
WALL_1E300 = (
    (REPO / "sim_camera/scenes/window.toml")
    .read_text()
    .replace("east_min_m = -10.0", "east_min_m = -1e300")
)


def _run(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(a) for a in args], capture_output=True, text=True, timeout=TIMEOUT_S, check=False
    )


def _one_line(text: str) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1, text
    assert "Traceback" not in text
    return lines[0]


@pytest.mark.parametrize(
    ("content", "says"),
    [
        ('{"schema": 1', "not valid JSON"),
        ('{"x": 1e400}', "1e400"),
        ('{"x": ' + "[" * 100_000 + "]" * 100_000 + "}", "nested"),
        ('{"x": 1' + "0" * 5000 + "}", "5001 digits"),
        (" " * (3 << 20), "larger than"),
    ],
)
def test_fly_with_a_bad_load_file_prints_one_line(tmp_path: Path, content: str, says: str) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    done = _run(FLY, "window", "--in-process", "--no-log", "--load", bad)
    assert done.returncode == 2
    assert done.stdout == ""
    line = _one_line(done.stderr)
    assert line.startswith("pfcbg-fly window: ") and str(bad) in line and says in line


def test_fly_with_a_bad_url_prints_one_line() -> None:
    done = _run(FLY, "window", "--connect", "bogus", "--no-log")
    assert done.returncode == 1
    line = _one_line(done.stdout)
    assert "connect_url" in line and "'bogus'" in line
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize(
    ("content", "says"),
    [
        (WALL_1E300, "walls[0].east_min_m"),
        ("name = [", "not valid TOML"),
        (None, "cannot read"),
    ],
)
def test_sitl_with_a_bad_scene_prints_one_line(
    tmp_path: Path, content: str | None, says: str
) -> None:
    scene = tmp_path / "bad.toml"
    if content is not None:
        scene.write_text(content)
    done = _run(SITL, "--scene", scene, "-i", "61")
    assert done.returncode == 2
    line = _one_line(done.stderr)
    assert line.startswith("m100-sitl: ") and says in line
    assert done.stdout == ""


# m100-sitl's own main, announcing when its imports are done (a signal during the imports
# of any Python program is its KeyboardInterrupt or default death, not the SITL's concern);
# SIGTERM is taken over first, as main's first line does
_SITL_MAIN = (
    "import signal, sys; import aircraft.sitl.cli as cli; "
    "signal.signal(signal.SIGTERM, signal.default_int_handler); "
    "print('imported', flush=True); sys.exit(cli.main(sys.argv[1:]))"
)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
# 0.02 s, not 0: a signal the instant "imported" is read lands in the harness's own print
# and call, before main's first line (a KeyboardInterrupt of the harness, seen on a quiet
# machine), not in the SITL's set-up that the test is about
@pytest.mark.parametrize("delay_s", [0.02, 0.3])
def test_a_signal_while_the_sitl_loads_its_scene_stops_it(
    tmp_path: Path, sig: signal.Signals, delay_s: float
) -> None:
    scene = tmp_path / "largest.toml"
    scene.write_text(largest_scene_text())  # the slowest valid scene (sim_camera's limits)
    instance = str(62 + int(sig) % 2 + 2 * int(delay_s > 0.1))
    proc = subprocess.Popen(
        [sys.executable, "-c", _SITL_MAIN, "--scene", str(scene), "-i", instance],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "imported"
        time.sleep(delay_s)  # 0.02 s: in main's set-up; 0.3 s: building the vehicle, loading
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=20.0)
    finally:
        if proc.returncode is None:
            proc.kill()
            proc.communicate(timeout=10.0)
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    last = out.strip().splitlines()[-1]
    assert last in ("m100-sitl: stopped while starting", "m100-sitl: stopped"), out
