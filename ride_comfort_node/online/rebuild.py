"""Engine changes built off the parameter service's path (ROS-free).

A run-time change of an engine parameter (`ride_comfort_node.online.params.ESTIMATOR_KEYS`)
needs a new estimator: loading a table, building the road and the estimator's matrices and
timing a few states (`ride_comfort_node.online.cost`) take from milliseconds to seconds. The
node's parameter callback only validates and pre-checks the change (cheap: values, the grid's
cost, the files by ``stat``) and answers; the build runs in the `EngineBuilder`'s thread, and
its `EngineOutcome` is handed to a callback, which the node turns into an atomic swap on its
executor thread (or, when the build failed, a one-line reason in the log and diagnostics, the
running estimator kept).

Newest request wins: a request made while another is waiting replaces it; a request made
while one is being built is built next, and the outcome of the older one is then stale
(`EngineOutcome.request.serial` below `EngineBuilder.latest`): the node discards it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["EngineBuilder", "EngineOutcome", "EngineRequest", "one_line"]


def one_line(exc: BaseException, limit: int = 1000) -> str:
    """``"Type: message"`` of `exc` on one line (whitespace runs joined), at most `limit`
    characters."""
    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


@dataclass(frozen=True)
class EngineRequest:
    """Build the engine of `params` (a `NodeParams`); `serial` orders the requests (1, 2, ...)."""

    params: object
    serial: int


@dataclass(frozen=True)
class EngineOutcome:
    """What building `request` gave: the engine and its cost model (None, None when it failed),
    the failure's one-line reason ("" on success), and the build's duration, s."""

    request: EngineRequest
    engine: object
    cost: object
    error: str
    build_s: float


class EngineBuilder:
    """Builds requested engines in a thread of its own, newest request first.

    Parameters
    ----------
    build : callable
        ``build(params) -> (engine, cost)``; any exception is a failed build (its one-line
        reason in the outcome).
    done : callable
        ``done(outcome)``, called in the builder's thread after each build.
    clock : callable, optional
        Seconds of a monotonic clock (the build's duration).
    """

    def __init__(self, build: Callable, done: Callable[[EngineOutcome], None],
                 clock: Callable[[], float] = time.perf_counter):
        self._build, self._done, self._clock = build, done, clock
        self._cond = threading.Condition()
        self._waiting: EngineRequest | None = None
        self._building: EngineRequest | None = None
        self._serial = 0
        self._stopping = False
        self._thread = threading.Thread(target=self._loop, name="ride_comfort_engine_builder",
                                        daemon=True)
        self._thread.start()

    @property
    def latest(self) -> int:
        """Serial of the newest request: an outcome with a lower one is stale."""
        with self._cond:
            return self._serial

    @property
    def busy(self) -> bool:
        """True while a request waits or is being built."""
        with self._cond:
            return self._waiting is not None or self._building is not None

    def request(self, params) -> int:
        """Ask for the engine of `params` (replacing a request still waiting); its serial."""
        with self._cond:
            self._serial += 1
            self._waiting = EngineRequest(params, self._serial)
            self._cond.notify_all()
            return self._serial

    def stop(self, timeout_s: float = 10.0) -> None:
        """End the thread (a build in progress is not interrupted: waited for `timeout_s`)."""
        with self._cond:
            self._stopping = True
            self._waiting = None
            self._cond.notify_all()
        self._thread.join(timeout=timeout_s)

    def _loop(self) -> None:
        while True:
            with self._cond:
                while not (self._stopping or self._waiting is not None):
                    self._cond.wait()
                if self._stopping:
                    return
                req, self._waiting = self._waiting, None
                self._building = req
            outcome = self._run(req)
            with self._cond:
                self._building = None
                if self._stopping:
                    return
            self._done(outcome)

    def _run(self, req: EngineRequest) -> EngineOutcome:
        t0 = self._clock()
        try:
            engine, cost = self._build(req.params)
        except Exception as exc:  # noqa: BLE001 - any failure is reported with its reason
            return EngineOutcome(req, None, None, one_line(exc), self._clock() - t0)
        return EngineOutcome(req, engine, cost, "", self._clock() - t0)
