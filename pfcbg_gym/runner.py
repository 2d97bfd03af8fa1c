"""Running the platform's coroutines from Gymnasium's synchronous ``reset`` and ``step``.

- ``InlineRunner``, the in-process platform: its coroutines compute inline and never
  suspend (mission.inprocess), so one ``send(None)`` runs each to its end, in the caller's
  thread, with no event loop (it works inside a running one too, e.g. in a notebook).
- ``LoopThreadRunner``, MAVSDK: the platform lives on an event loop of its own in a
  background thread, which keeps following the vehicle's telemetry between two steps;
  each call is handed to that loop and waited for.
"""

import asyncio
import concurrent.futures
import threading
from collections.abc import Coroutine
from typing import Any, Protocol, TypeVar

from pfcbg_gym.errors import DriverError

T = TypeVar("T")


class Runner(Protocol):
    def run(self, coro: Coroutine[Any, Any, T]) -> T:
        """Run ``coro`` to its end and return its value (or raise what it raised)."""

    def close(self) -> None: ...


class InlineRunner:
    """Runs coroutines that never suspend: the in-process platform's."""

    def run(self, coro: Coroutine[Any, Any, T]) -> T:
        try:
            coro.send(None)
        except StopIteration as done:
            value: T = done.value
            return value
        coro.close()
        raise DriverError(
            "an in-process coroutine suspended: the in-process platform must compute inline"
        )

    def close(self) -> None:
        pass


class LoopThreadRunner:
    """An asyncio event loop in a daemon thread; ``run`` hands it a coroutine and waits."""

    def __init__(self, name: str = "pfcbg-gym-mavsdk") -> None:
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._serve, name=name, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._loop.run_forever()

    def run(self, coro: Coroutine[Any, Any, T]) -> T:
        if not self._thread.is_alive():
            coro.close()
            raise DriverError("the MAVSDK event loop has stopped (the environment was closed)")
        future = asyncio.run_coroutine_threadsafe(coro, self._loop)
        try:
            return future.result()
        except concurrent.futures.CancelledError as exc:
            raise DriverError("the MAVSDK call was cancelled") from exc

    def close(self) -> None:
        if not self._thread.is_alive():
            return
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=10.0)
        if not self._thread.is_alive():
            self._loop.close()
