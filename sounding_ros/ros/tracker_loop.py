"""The flight tracker's worker loop, without ROS (docs/tracking.md, sections 9 and 10):
woken at each update, the newest state's fall with drag (at most every
``drag_period_s``), one draw of the fall model's spread after it, and each body's
landing forecast (at most every ``landing_period_s`` of wall time: an accelerated
rehearsal does not multiply its cost). The work is done by a kernel
(``tracking/worker_kernel.py``): in a process of its own in the node, so that none of
it holds the update path's interpreter lock, or in this one. What comes of it goes to a
sink: the node's status and publishers, or the benchmark's tallies.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Any, Protocol

from sounding_ros.ros.tracker_core import TrackerCore
from sounding_ros.tracking.landing import LandingForecast
from sounding_ros.tracking.worker_kernel import (
    DragFall,
    KernelDied,
    KernelError,
    PlanInfo,
    SpreadStep,
)

__all__ = ["FallWorker", "WorkerSink", "FALLBACK_AFTER"]

#: a kernel process that died this many times in a row (no fall between) is given up:
#: the kernel runs in this process from then on (said)
FALLBACK_AFTER = 5


class WorkerSink(Protocol):
    """Where the worker's results and failures go."""

    def setting(self) -> tuple[float, float]:
        """The launcher setting (elevation, azimuth, deg) the plan follows."""

    def error(self, kind: str, text: str) -> None:
        """A failure of the work, said; the worker goes on."""

    def plan(self, info: PlanInfo) -> None:
        """A plan flown (or not: ``info.ok``), in a new environment or setting."""

    def spread(self, step: SpreadStep, fall: DragFall) -> None:
        """A spread completed (``step.spread``, None with too few draws landed), in
        force in the core already."""

    def forecast(self, forecast: LandingForecast) -> None:
        """Each body's landing from the newest state."""


class FallWorker:
    """One thread driving the kernel: its calls are waits on the kernel's pipe (or the
    kernel's own work, in this process)."""

    def __init__(self, core: TrackerCore, kernel: Any, sink: WorkerSink,
                 drag_period_s: float, landing_period_s: float,
                 spread_period_s: float = 5.0, record: bool = False,
                 retry_s: float = 0.5) -> None:
        self.core, self.kernel, self.sink = core, kernel, sink
        self.drag_period_s, self.landing_period_s = drag_period_s, landing_period_s
        self.spread_period_s = spread_period_s
        self.retry_s = retry_s              # the first wait after a kernel's death, s
        #: wall time of each call, when recorded (the benchmark's)
        self.timings: dict[str, list[float]] | None = (
            {"fall": [], "spread": [], "forecast": []} if record else None)
        self.deaths = 0
        self._in_a_row = 0                  # deaths since the last fall
        self._last: LandingForecast | None = None   # outlives a kernel process
        self._sent: tuple[Any, tuple[float, float]] | None = None   # (env, setting)
        self._info: PlanInfo | None = None
        # monotonic wall times of the last forecast and spread; the body the spread's
        # falls flew (None: the whole vehicle); whether a spread is part-way
        self._forecast_at = self._spread_at = -math.inf
        self._spread_mode: tuple[str, int] | None = None
        self._pending = False
        self._wake, self._stop = threading.Event(), threading.Event()
        self._thread = threading.Thread(target=self._loop, name="tracker_worker",
                                        daemon=True)

    def start(self) -> FallWorker:
        self._thread.start()
        return self

    def wake(self) -> None:
        self._wake.set()

    def stop(self) -> None:
        """End the loop, then the kernel (its process)."""
        self._stop.set()
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(timeout=10.0)
        self.kernel.close()

    def _timed(self, what: str, name: str, *args: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return self.kernel.call(name, *args)
        finally:
            if self.timings is not None:
                self.timings[what].append(time.perf_counter() - t0)

    def _configure(self):
        """The core's environment and the sink's setting sent when they changed (a
        fall is flown in the environment of its time: a wind profile that came while
        the plan was flown is sent before the next fall); the environment sent."""
        env, setting = self.core.env, self.sink.setting()
        if self._sent is None or self._sent[0] is not env or self._sent[1] != setting:
            self.kernel.call("configure", env, setting)
            self._sent = (env, setting)
        return env

    def _sync(self) -> PlanInfo:
        """:meth:`_configure`, then the plan (flown in the kernel once per environment
        and setting), said when it is new."""
        self._configure()
        info = self.kernel.call("plan_info")
        if self._info is None or info.version != self._info.version:
            self._info = info
            self.sink.plan(info)
        return info

    def _lost(self, exc: KernelDied) -> float:
        """The kernel's process died: said; everything it held is sent again, its
        spread so far is lost; after ``FALLBACK_AFTER`` in a row the kernel runs in
        this process. The wait before the next try (s), doubling from ``retry_s``."""
        self.deaths += 1
        self._in_a_row += 1
        self._sent = self._info = None
        self._spread_mode, self._pending = None, False
        text = f"{exc} ({self.deaths} in all)"
        local = getattr(self.kernel, "local", None)
        if self._in_a_row >= FALLBACK_AFTER and local is not None:
            self.kernel.close()
            self.kernel = local()
            text += (f"; {self._in_a_row} in a row: the worker runs in the node's "
                     "process from now on")
        self.sink.error("worker_process_died", text)
        return min(30.0, self.retry_s * 2.0 ** (self._in_a_row - 1))

    def _synced(self) -> PlanInfo | None:
        """:meth:`_sync`, an error of the kernel's said (the falls go on without the
        plan: the whole vehicle's)."""
        try:
            return self._sync()
        except KernelError as exc:
            self.sink.error("worker_failed", f"the worker's kernel: {exc}")
            return None

    def _loop(self) -> None:
        done = -math.inf                    # the flight time of the last state worked
        first = True                        # the kernel started and the plan flown
        while not self._stop.is_set():      # before the first state comes
            if not first:
                self._wake.wait(timeout=1.0)
                self._wake.clear()
            first = False
            if self._stop.is_set():
                return
            try:
                st = self.core.latest_state()
                if st is None or st.time_s <= done:
                    # nothing new to fly: the kernel up and the plan flown meanwhile
                    self._synced()
                    continue
                self._work(st)
                done, self._in_a_row = st.time_s, 0
            except KernelDied as exc:
                if self._stop.is_set():     # closed by stop()
                    return
                self._stop.wait(self._lost(exc))
                continue
            except Exception as exc:  # noqa: BLE001 - the loop never dies unsaid
                self.sink.error("worker_failed", f"the worker's loop: {exc!r}")
            self._stop.wait(self.drag_period_s)

    def _work(self, st) -> None:
        """The fall of ``st`` first (in the environment of now), then the plan (when
        the environment or the setting changed), a draw of the spread, the forecast
        when due; a failure of one is said, the others go on (the kernel's death is
        the caller's)."""
        body = self.core.filter.separated
        # the tracked body's fall needs the plan: the kernel flies it first if dropped
        sep = body.name if (body is not None and st.time_s >= body.time_s
                            and self._info is not None and self._info.ok) else None
        fall = None
        try:
            env = self._configure()
            fall = self._timed("fall", "fall", st, sep)
            if self.core.env is env:        # not of a wind that has been replaced since
                self.core.set_fall(fall)
            self._burnout_said(fall, sep)
        except KernelDied:
            raise
        except Exception as exc:  # noqa: BLE001 - the worker reports and goes on
            self.sink.error("drag_iip_failed", f"the IIP with drag at {st.time_s:.2f} "
                            f"s: {exc!r}")
        info = self._synced()
        if fall is not None:
            self._spread(fall, sep, info)
        if time.monotonic() - self._forecast_at >= self.landing_period_s:
            try:
                f = self._timed("forecast", "forecast", st, self._last)
                if f is not None:
                    self._last = f
                    self.sink.forecast(f)
            except KernelDied:
                raise
            except Exception as exc:  # noqa: BLE001 - the worker reports and goes on
                self.sink.error("landing_forecast_failed", f"the landing forecast at "
                                f"{st.time_s:.2f} s: {exc!r}")
            self._forecast_at = time.monotonic()

    def _burnout_said(self, fall: DragFall, sep: str | None) -> None:
        """A fall of the powered flight without its predicted burnout state's fall (the
        prediction or that fall failed) is said: past the burnout the powered fall is
        carried, which the worker's next fall of the coast ends."""
        rk = self.core.rocket
        if sep is not None or rk.motor is None or rk.staged \
                or not fall.time_s < rk.burn_time_s:
            return
        b = fall.burnout
        if b is None or not b.drag.ok:
            why = fall.reason if b is None else b.drag.reason
            self.sink.error("burnout_fall_failed", f"the fall of the burnout state "
                            f"predicted from {fall.time_s:.2f} s: {why}; past the burnout "
                            "the fall of the powered flight is carried")

    def _spread(self, fall: DragFall, sep: str | None, info: PlanInfo | None) -> None:
        """One draw of the spread after each fall (so that a spread never holds up the
        next fall), a new spread at most every ``spread_period_s``."""
        mode = None if sep is None or info is None else (sep, info.version)
        if mode != self._spread_mode:
            # the fall's body changed (the separation): the draws so far are of another
            # fall; the spread in force stays until the new one is in
            # (ImpactPrediction.fall_spread_age_s says how old it is)
            self.kernel.call("restart_spread")
            self._spread_at, self._spread_mode, self._pending = -math.inf, mode, False
        if not fall.drag.ok or not (self._pending or time.monotonic() - self._spread_at
                                    >= self.spread_period_s):
            return
        try:
            step = self._timed("spread", "spread_draw", fall, sep)
        except KernelDied:
            raise
        except Exception as exc:  # noqa: BLE001 - the worker reports and goes on
            step = SpreadStep(True, None, repr(exc))
        self._pending = not step.done
        if step.error:
            self.sink.error("fall_spread_failed", f"the fall model's spread at "
                            f"{fall.time_s:.2f} s: {step.error}")
        elif step.done:
            self.core.set_spread(step.spread)
            self.sink.spread(step, fall)
        if step.done:
            self._spread_at = time.monotonic()
