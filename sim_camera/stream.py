"""The camera as a real vehicle publishes it: MJPEG over HTTP on loopback, stamped with sim time.

Endpoints (``http://127.0.0.1:PORT``):

- ``GET /stream.mjpg``: ``multipart/x-mixed-replace`` MJPEG that ``cv2.VideoCapture``
  opens by URL. Each part carries ``X-Sim-Time-S`` (the simulated time the frame was
  taken, seconds) and ``X-Frame-Index``. A slow client skips to the newest frame.
- ``GET /frame.jpg?at_or_after_s=T[&timeout_s=S]``: one JPEG, the FIRST frame taken at
  or after simulated time T (waits up to S seconds, default 5, for it to be taken);
  stamp in ``X-Sim-Time-S``. 504 on timeout, 410 when that frame has already left the
  history, 400 on a malformed query. Without ``at_or_after_s``: the newest frame.
- ``GET /info``: JSON with the newest stamp, frame count and image size.
- ``GET /PREFIX/NAME``: a file a ``serve_files`` lookup gives (the SITL's photos), else 404.

Frames come from whoever steps the simulator: ``await stream.publish(t, image)`` from
the event loop (JPEG encoding runs in a worker thread), ``stream.publish_threadsafe``
from another thread, or ``stream.feed(queue_or_callable)`` as a task. Stamps must
increase; ``reset()`` starts a new episode (clears the history).
"""

import asyncio
import contextlib
import json
import math
import threading
from collections import deque
from collections.abc import Awaitable, Callable, Mapping
from dataclasses import dataclass
from urllib.parse import parse_qs, urlsplit

import cv2
import numpy as np
from numpy.typing import NDArray

from sim_camera.errors import StreamError
from sim_camera.protocol import (
    AT_OR_AFTER_QUERY,
    FRAME_INDEX_HEADER,
    FRAME_PATH,
    INFO_LATEST_SIM_TIME_KEY,
    INFO_PATH,
    INFO_STREAM_URL_KEY,
    JPEG_QUALITY,
    MJPEG_PATH,
    SIM_TIME_HEADER,
    TIMEOUT_QUERY,
)

BOUNDARY = "simcamframe"
MAX_REQUEST_BYTES = 8192
REQUEST_TIMEOUT_S = 5.0
DEFAULT_WAIT_S = 5.0
MAX_WAIT_S = 60.0
# Client connections served at once (MJPEG viewers and /frame.jpg waits together); one
# more is answered 503 at once and closed.
DEFAULT_MAX_CONNECTIONS = 32

# what a feed yields: (sim_time_s, image_bgr), or None to stop
FeedItem = tuple[float, NDArray[np.uint8]] | None


@dataclass(frozen=True)
class EncodedFrame:
    index: int  # 0, 1, 2, ... since the stream started (not reset by reset())
    sim_time_s: float
    jpeg: bytes
    width_px: int
    height_px: int


def encode_jpeg(image_bgr: NDArray[np.uint8], quality: int) -> bytes:
    if not isinstance(image_bgr, np.ndarray) or image_bgr.dtype != np.uint8:
        raise StreamError("image_bgr: must be a uint8 numpy array")
    if image_bgr.ndim not in (2, 3) or (image_bgr.ndim == 3 and image_bgr.shape[2] != 3):
        raise StreamError(f"image_bgr: must be (H, W) or (H, W, 3), got {image_bgr.shape}")
    ok, buf = cv2.imencode(".jpg", image_bgr, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise StreamError("JPEG encoding failed")
    return buf.tobytes()


class CameraStream:
    """An asyncio MJPEG-over-HTTP server. Use ``async with CameraStream() as s:``."""

    def __init__(
        self,
        host: str = "127.0.0.1",
        port: int = 0,
        jpeg_quality: int = JPEG_QUALITY,
        history_frames: int = 256,
        max_connections: int = DEFAULT_MAX_CONNECTIONS,
    ) -> None:
        if host not in ("127.0.0.1", "localhost", "::1"):
            raise StreamError(f"host: the camera stream serves loopback only, got {host!r}")
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise StreamError(f"port: must be 0 (ephemeral) or 1..65535, got {port!r}")
        if not isinstance(jpeg_quality, int) or not 1 <= jpeg_quality <= 100:
            raise StreamError(f"jpeg_quality: must be 1..100, got {jpeg_quality!r}")
        if not isinstance(history_frames, int) or history_frames < 1:
            raise StreamError(f"history_frames: must be a positive integer, got {history_frames!r}")
        if isinstance(max_connections, bool) or not isinstance(max_connections, int):
            raise StreamError(f"max_connections: must be an integer, got {max_connections!r}")
        if max_connections < 1:
            raise StreamError(f"max_connections: must be >= 1, got {max_connections!r}")
        self._max_connections = max_connections
        self.refused_connections = 0  # answered 503 for the cap
        self._host = host
        self._port = port
        self._quality = jpeg_quality
        self._history: deque[EncodedFrame] = deque(maxlen=history_frames)
        self._next_index = 0
        self._last_time_s = -math.inf
        self._evicted_up_to_s = -math.inf  # frames at or before this stamp have been dropped
        self._new_frame: asyncio.Condition | None = None
        self._server: asyncio.Server | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._clients: set[asyncio.Task[None]] = set()
        self._publish_lock = threading.Lock()
        self._closing = False
        self._file_routes: dict[str, Callable[[str], bytes | None]] = {}

    # ------------------------------------------------------------- lifecycle

    async def start(self) -> None:
        if self._server is not None:
            raise StreamError("the stream is already started")
        self._loop = asyncio.get_running_loop()
        self._new_frame = asyncio.Condition()
        try:
            self._server = await asyncio.start_server(self._handle, self._host, self._port)
        except OSError as exc:
            raise StreamError(f"cannot listen on {self._host}:{self._port}: {exc}") from exc
        self._port = self._server.sockets[0].getsockname()[1]

    async def stop(self) -> None:
        """Close the listener and every client connection; idempotent."""
        self._closing = True
        server, self._server = self._server, None
        if server is not None:
            server.close()
        for task in list(self._clients):
            task.cancel()
        for task in list(self._clients):
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        if server is not None:
            with contextlib.suppress(Exception):
                async with asyncio.timeout(2.0):
                    await server.wait_closed()

    async def __aenter__(self) -> "CameraStream":
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.stop()

    def serve_files(self, prefix: str, lookup: Callable[[str], bytes | None]) -> None:
        """GET ``prefix`` + NAME (prefix like "/images/") answers ``lookup(NAME)`` as a JPEG,
        404 when it gives None. ``lookup`` runs on the event loop: it must not block."""
        if not (prefix.startswith("/") and prefix.endswith("/")) or prefix == "/":
            raise StreamError(f"prefix: must be like '/name/', got {prefix!r}")
        self._file_routes[prefix] = lookup

    @property
    def port(self) -> int:
        if self._server is None and not self._closing:
            raise StreamError("the stream is not started")
        return self._port

    @property
    def url(self) -> str:
        """The MJPEG stream URL (what the MAVLink camera component advertises)."""
        return f"http://127.0.0.1:{self.port}{MJPEG_PATH}"

    @property
    def frame_url(self) -> str:
        return f"http://127.0.0.1:{self.port}{FRAME_PATH}"

    @property
    def connections(self) -> int:
        """Client connections being served now."""
        return len(self._clients)

    @property
    def latest(self) -> EncodedFrame | None:
        return self._history[-1] if self._history else None

    # ------------------------------------------------------------- producing

    async def publish(self, sim_time_s: float, image_bgr: NDArray[np.uint8]) -> EncodedFrame:
        """Encode (in a worker thread) and publish one frame taken at ``sim_time_s``."""
        t = self._check_time(sim_time_s)
        jpeg = await asyncio.to_thread(encode_jpeg, image_bgr, self._quality)
        return await self._add(t, jpeg, image_bgr.shape[1], image_bgr.shape[0])

    def publish_threadsafe(
        self, sim_time_s: float, image_bgr: NDArray[np.uint8], timeout_s: float = 5.0
    ) -> EncodedFrame:
        """Publish from a thread other than the event loop's (encodes in the caller's thread)."""
        if self._loop is None:
            raise StreamError("the stream is not started")
        t = self._check_time(sim_time_s)
        jpeg = encode_jpeg(image_bgr, self._quality)
        fut = asyncio.run_coroutine_threadsafe(
            self._add(t, jpeg, image_bgr.shape[1], image_bgr.shape[0]), self._loop
        )
        return fut.result(timeout_s)

    async def feed(
        self,
        source: asyncio.Queue[FeedItem] | Callable[[], Awaitable[FeedItem]],
    ) -> None:
        """Publish (sim_time_s, image_bgr) items from a queue or an async callable until it
        yields None (or the task is cancelled)."""
        while True:
            item = await (source.get() if isinstance(source, asyncio.Queue) else source())
            if item is None:
                return
            t, image = item
            await self.publish(t, image)

    def reset(self) -> None:
        """Start a new episode: forget the history; stamps may start again from any value."""
        with self._publish_lock:
            self._history.clear()
            self._last_time_s = -math.inf
            self._evicted_up_to_s = -math.inf

    def _check_time(self, sim_time_s: float) -> float:
        try:
            t = float(sim_time_s)
        except (TypeError, ValueError) as exc:
            raise StreamError(f"sim_time_s: must be a number, got {sim_time_s!r}") from exc
        if not math.isfinite(t):
            raise StreamError(f"sim_time_s: must be finite, got {t}")
        if t <= self._last_time_s:
            raise StreamError(
                f"sim_time_s: stamps must increase, got {t} after {self._last_time_s}"
            )
        return t

    async def _add(self, t: float, jpeg: bytes, w: int, h: int) -> EncodedFrame:
        with self._publish_lock:
            if t <= self._last_time_s:  # a concurrent publish got in first
                raise StreamError(f"sim_time_s: stamps must increase, got {t}")
            frame = EncodedFrame(self._next_index, t, jpeg, int(w), int(h))
            if len(self._history) == self._history.maxlen:
                self._evicted_up_to_s = self._history[0].sim_time_s
            self._history.append(frame)
            self._next_index += 1
            self._last_time_s = t
        if self._new_frame is not None:
            async with self._new_frame:
                self._new_frame.notify_all()
        return frame

    def _condition(self) -> asyncio.Condition:
        if self._new_frame is None:
            raise StreamError("the stream is not started")
        return self._new_frame

    def _first_at_or_after(self, t: float) -> EncodedFrame | None:
        for f in self._history:
            if f.sim_time_s >= t:
                return f
        return None

    # ------------------------------------------------------------- serving

    async def _handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        if len(self._clients) >= self._max_connections:
            self.refused_connections += 1
            with contextlib.suppress(ConnectionError, asyncio.CancelledError):
                await self._respond(writer, 503, "text/plain", b"too many connections\n")
            writer.close()
            return
        if task is not None:
            self._clients.add(task)
        try:
            try:
                async with asyncio.timeout(REQUEST_TIMEOUT_S):
                    head = await reader.readuntil(b"\r\n\r\n")
            except (TimeoutError, asyncio.IncompleteReadError, asyncio.LimitOverrunError):
                return
            if len(head) > MAX_REQUEST_BYTES:
                await self._respond(writer, 431, "text/plain", b"request too large\n")
                return
            try:
                method, target, _version = head.split(b"\r\n", 1)[0].decode("latin-1").split(" ")
            except ValueError:
                await self._respond(writer, 400, "text/plain", b"malformed request line\n")
                return
            if method != "GET":
                await self._respond(writer, 405, "text/plain", b"only GET\n")
                return
            url = urlsplit(target)
            if url.path == MJPEG_PATH:
                await self._serve_mjpeg(writer)
            elif url.path == FRAME_PATH:
                await self._serve_frame(reader, writer, url.query)
            elif url.path == INFO_PATH:
                latest = self.latest
                info = {
                    INFO_LATEST_SIM_TIME_KEY: latest.sim_time_s if latest else None,
                    "frames": self._next_index,
                    "width_px": latest.width_px if latest else None,
                    "height_px": latest.height_px if latest else None,
                    INFO_STREAM_URL_KEY: self.url,
                }
                await self._respond(writer, 200, "application/json", json.dumps(info).encode())
            elif (served := self._served_file(url.path)) is not None:
                await self._respond(writer, 200, "image/jpeg", served)
            else:
                await self._respond(writer, 404, "text/plain", b"not found\n")
        except (ConnectionError, asyncio.CancelledError):
            pass
        finally:
            if task is not None:
                self._clients.discard(task)
            writer.close()
            with contextlib.suppress(Exception):
                async with asyncio.timeout(1.0):
                    await writer.wait_closed()

    def _served_file(self, path: str) -> bytes | None:
        for prefix, lookup in self._file_routes.items():
            if path.startswith(prefix):
                return lookup(path[len(prefix) :])
        return None

    async def _respond(
        self,
        writer: asyncio.StreamWriter,
        status: int,
        ctype: str,
        body: bytes,
        extra: Mapping[str, str] | None = None,
    ) -> None:
        reason = {
            200: "OK",
            400: "Bad Request",
            404: "Not Found",
            405: "Method Not Allowed",
            410: "Gone",
            431: "Request Header Fields Too Large",
            503: "Service Unavailable",
            504: "Gateway Timeout",
        }[status]
        lines = [
            f"HTTP/1.1 {status} {reason}",
            f"Content-Type: {ctype}",
            f"Content-Length: {len(body)}",
            "Cache-Control: no-cache",
            "Connection: close",
        ]
        for k, v in (extra or {}).items():
            lines.append(f"{k}: {v}")
        writer.write(("\r\n".join(lines) + "\r\n\r\n").encode("latin-1") + body)
        await writer.drain()

    async def _serve_frame(
        self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter, query: str
    ) -> None:
        q = parse_qs(query)
        try:
            wait_s = float(q.get(TIMEOUT_QUERY, [DEFAULT_WAIT_S])[0])
            at = q.get(AT_OR_AFTER_QUERY)
            t = float(at[0]) if at else None
            if not math.isfinite(wait_s) or not 0.0 <= wait_s <= MAX_WAIT_S:
                raise ValueError(TIMEOUT_QUERY)
            if t is not None and not math.isfinite(t):
                raise ValueError(AT_OR_AFTER_QUERY)
        except ValueError:
            await self._respond(writer, 400, "text/plain", b"bad at_or_after_s or timeout_s\n")
            return
        # The wait ends with the client: its end of the connection closing (EOF after
        # the request) stops the wait at once, so a gone client holds no socket.
        waiting = asyncio.ensure_future(self._wait_frame(t))
        hung_up = asyncio.ensure_future(_client_gone(reader))
        try:
            done, _ = await asyncio.wait(
                (waiting, hung_up), timeout=wait_s, return_when=asyncio.FIRST_COMPLETED
            )
        finally:
            for fut in (waiting, hung_up):
                fut.cancel()
        if waiting not in done:
            if hung_up in done:
                return  # the client hung up: nothing to answer
            await self._respond(writer, 504, "text/plain", b"no such frame yet\n")
            return
        frame = waiting.result()
        if frame is None:  # evicted
            msg = f"the first frame at or after {t} s has left the history\n".encode()
            await self._respond(writer, 410, "text/plain", msg)
            return
        await self._respond(
            writer,
            200,
            "image/jpeg",
            frame.jpeg,
            {SIM_TIME_HEADER: repr(frame.sim_time_s), FRAME_INDEX_HEADER: str(frame.index)},
        )

    async def _wait_frame(self, t: float | None) -> EncodedFrame | None:
        """The newest frame (t None) or the first at or after ``t``; None if evicted."""
        cond = self._condition()
        async with cond:
            while True:
                if t is None:
                    frame = self.latest
                else:
                    if t <= self._evicted_up_to_s:
                        return None
                    frame = self._first_at_or_after(t)
                if frame is not None:
                    return frame
                await cond.wait()

    async def _serve_mjpeg(self, writer: asyncio.StreamWriter) -> None:

        writer.write(
            (
                "HTTP/1.1 200 OK\r\n"
                f"Content-Type: multipart/x-mixed-replace; boundary={BOUNDARY}\r\n"
                "Cache-Control: no-cache\r\nConnection: close\r\n\r\n"
            ).encode("latin-1")
        )
        await writer.drain()
        sent_index = -1
        cond = self._condition()
        while not self._closing:
            async with cond:
                while True:
                    frame = self.latest
                    if frame is not None and frame.index != sent_index:
                        break
                    await cond.wait()
            sent_index = frame.index
            part = (
                f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\n"
                f"Content-Length: {len(frame.jpeg)}\r\n"
                f"{SIM_TIME_HEADER}: {frame.sim_time_s!r}\r\n{FRAME_INDEX_HEADER}: {frame.index}\r\n\r\n"
            ).encode("latin-1")
            writer.write(part + frame.jpeg + b"\r\n")
            await writer.drain()


async def _client_gone(reader: asyncio.StreamReader) -> None:
    """Returns once the client's side of the connection has closed (bytes it sends after
    its request are read and dropped)."""
    with contextlib.suppress(ConnectionError):
        while await reader.read(1024):
            pass
