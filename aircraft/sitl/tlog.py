"""Telemetry logs in the .tlog format of QGroundControl and MAVProxy.

A .tlog is a plain concatenation of records: an 8-byte big-endian unsigned
timestamp (wall clock, microseconds since the Unix epoch) followed by one complete
MAVLink packet as it went over the wire. pymavlink's ``mavlogdump.py`` reads it.
"""

import struct
import time
from pathlib import Path
from typing import BinaryIO

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Appends every packet in and out to one file. Not thread-safe: one writer (the loop)."""

    def __init__(self, path: Path, *, flush_interval_s: float = 1.0) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: BinaryIO | None = self.path.open("wb")
        self._flush_interval_s = flush_interval_s
        self._last_flush_wall_s = time.monotonic()
        self.records_written = 0

    def write(self, packet: bytes, wall_time_s: float | None = None) -> None:
        if self._file is None or not packet:
            return
        stamp_us = int((time.time() if wall_time_s is None else wall_time_s) * 1e6)
        self._file.write(_STAMP.pack(stamp_us) + bytes(packet))
        self.records_written += 1
        now_s = time.monotonic()
        if now_s - self._last_flush_wall_s >= self._flush_interval_s:
            self._file.flush()
            self._last_flush_wall_s = now_s

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def read_tlog(path: Path) -> list[tuple[float, bytes]]:
    """(wall time s, packet) records of a tlog written by TlogWriter (for tests and tools).

    Packet boundaries come from the MAVLink length byte (v1 0xFE / v2 0xFD framing).
    """
    data = Path(path).read_bytes()
    records: list[tuple[float, bytes]] = []
    i = 0
    while i + 8 + 2 <= len(data):
        (stamp_us,) = _STAMP.unpack_from(data, i)
        magic, payload_len = data[i + 8], data[i + 9]
        if magic == 0xFD:
            signed = data[i + 10] & 0x01 if i + 10 < len(data) else 0
            length = 10 + payload_len + 2 + (13 if signed else 0)
        elif magic == 0xFE:
            length = 6 + payload_len + 2
        else:
            raise ValueError(f"not a MAVLink packet at offset {i + 8}")
        records.append((stamp_us / 1e6, data[i + 8 : i + 8 + length]))
        i += 8 + length
    return records
