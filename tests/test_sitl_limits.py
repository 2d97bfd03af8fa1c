"""Bounded growth: the .tlog's size cap with rotation, the camera server's connection
cap and its /frame.jpg wait ending with the client, the CLI's battery options."""

from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from aircraft.sitl.tlog import TlogWriter, read_tlog, rotated_path


def _packet(i: int) -> bytes:
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    msg = mavlink.MAVLink_heartbeat_message(2, 12, 0, i, 4, 3)
    return bytes(msg.pack(mav))


def test_tlog_rotates_at_the_cap_and_keeps_n_files(tmp_path: Path) -> None:
    path = tmp_path / "sitl-1.tlog"
    writer = TlogWriter(path, max_bytes=4096, keep_files=3)
    record_bytes = 8 + len(_packet(0))
    for i in range(1000):
        writer.write(_packet(i), wall_time_s=1000.0 + i)
    writer.close()
    files = sorted(tmp_path.iterdir())
    assert files == sorted([path, rotated_path(path, 1), rotated_path(path, 2)])
    for f in files:
        assert f.stat().st_size <= 4096
        assert len(read_tlog(f)) > 0  # each a complete .tlog
    # The newest records are kept, in order across the files (oldest file first).
    stamps = [t for f in reversed(writer.files()) for t, _ in read_tlog(f)]
    assert stamps == sorted(stamps) and stamps[-1] == 1000.0 + 999
    assert writer.rotations == (1000 * record_bytes - 1) // ((4096 // record_bytes) * record_bytes)
    total = sum(f.stat().st_size for f in files)
    assert total <= 3 * 4096


def test_tlog_without_cap_is_one_file(tmp_path: Path) -> None:
    path = tmp_path / "a.tlog"
    writer = TlogWriter(path, max_bytes=None)
    for i in range(300):
        writer.write(_packet(i))
    writer.close()
    assert list(tmp_path.iterdir()) == [path] and len(read_tlog(path)) == 300
