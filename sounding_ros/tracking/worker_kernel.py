"""The flight tracker's heavy work, in a process of its own (issue 28; docs/tracking.md,
section 9): the IIP with drag of a state, one draw of the fall model's spread, the
planned mission and each body's landing forecast from a state.

Why a process and not a thread: the tracker's update path (the EKF, the vacuum IIP, the
carry, the range status: about 4 ms of CPU) shares one interpreter lock with whatever
else runs in its process. A worker thread's 6-DoF falls (12-100 ms each, in numba and
numpy with the lock held between their calls) put the update's p99 latency at 28-31 ms
with an idle second core (bench/RESULTS.md), against 11.9 ms without them. In a process
of its own the worker's work takes the other core and none of the lock; the tracker's
thread that drives it only waits on a pipe.

:class:`FallKernel` holds the work's state (the environment, the launcher setting, the
plan flown in them, the spread's draws so far, the last forecast) and is the same object
in both places: :class:`LocalKernel` calls it in this process (``worker_process: false``,
and the benchmark's A/B), :class:`KernelProcess` in a spawned child, over a pipe. Each
call's value or error comes back as the call's own; a child that died is said
(:class:`KernelDied`) and started again at the next call, the environment and the
setting sent to it again.
"""

from __future__ import annotations

import math
import multiprocessing
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from sounding_ros.env.environment import Environment
from sounding_ros.errors import ConfigError, FlightError
from sounding_ros.tracking.fall_spread import SPREAD_DRAWS, FallSpread, SpreadAccumulator
from sounding_ros.tracking.filter import PointMassModel, SeparatedBody
from sounding_ros.tracking.iip import (
    IipStatus,
    ImpactPoint,
    TrackState,
    drag_iip,
    iip_jacobian,
    vacuum_iip,
)
from sounding_ros.tracking.landing import (
    LandingForecast,
    PlannedSequence,
    forecast_landings,
    separated_iip,
)
from sounding_ros.vehicle.rocket import Rocket

__all__ = ["DragFall", "FallKernel", "KernelDied", "KernelError", "KernelProcess",
           "LocalKernel", "PlanInfo", "SpreadStep", "compute_fall", "with_burnout"]


@dataclass(frozen=True)
class DragFall:
    """The worker's result for the state at ``time_s``: the IIP with drag, the vacuum
    IIP with and without J2 (their difference is carried as the J2 offset), and the
    vacuum IIP's Jacobian (None when it could not be had: the reason says why).

    Of a state under thrust, also ``burnout``: the fall of the burnout state the process
    model predicts from it (its ``predicted_from_s`` this state's time), what the
    tracker carries once the motor has burnt out and no fall of the coast is in yet
    (docs/tracking.md, section 9)."""

    state: TrackState
    drag: ImpactPoint
    vacuum_j2: ImpactPoint
    vacuum_bare: ImpactPoint
    jacobian: np.ndarray | None
    reason: str = ""
    compute_s: float = math.nan
    burnout: DragFall | None = None
    #: the time of the estimate this fall's state was predicted from (NaN: the state is
    #: an estimate itself)
    predicted_from_s: float = math.nan

    @property
    def time_s(self) -> float:
        return self.state.time_s

    def carried_at(self, t: float) -> DragFall:
        """The fall the tracker carries at ``t``: past the burnout the predicted burnout
        state's (when it flew), else this one (tracker_core; the replay the same)."""
        b = self.burnout
        return b if b is not None and t >= b.time_s and b.drag.ok else self

    @property
    def source_time_s(self) -> float:
        """The time of the estimate behind the fall (what its age counts from)."""
        return self.time_s if math.isnan(self.predicted_from_s) else self.predicted_from_s


def compute_fall(rocket: Rocket, env: Environment, state: TrackState,
                 fall_of: Callable[[TrackState], ImpactPoint] | None = None) -> DragFall:
    """The heavy part (12-100 ms): the IIP with drag, the vacuum IIP with J2, the
    Jacobian. ``fall_of``: the IIP with drag of a state (default: the rocket's 6-DoF
    fall with its motor cut; after the separation, the tracked body's descent)."""
    t0 = time.perf_counter()
    try:
        drag = drag_iip(rocket, state, env) if fall_of is None else fall_of(state)
    except (FlightError, ValueError, RuntimeError) as exc:
        drag = ImpactPoint(IipStatus.FAILED, f"the fall with drag failed: {exc}", "drag",
                           state.time_s)
    vac_j2 = vacuum_iip(state, env)
    bare = vacuum_iip(state, env, j2=False)
    jac, why = None, ""
    if bare.ok:
        try:
            _, jac = iip_jacobian(state, env, j2=False)
        except FlightError as exc:
            why = str(exc)
    return DragFall(state, drag, vac_j2, bare, jac, why, time.perf_counter() - t0)


def with_burnout(rocket: Rocket, env: Environment, fall: DragFall,
                 powered: PointMassModel) -> DragFall:
    """``fall`` (of the vehicle's state, not a separated body's) with the fall of the
    burnout state ``powered`` (the tracker's process model, its rail axis the
    launcher's) predicts from its state, when that is under thrust; why not, in its
    reason, when the prediction fails. A single-stage vehicle's alone: the IIP with
    drag of a stack is not flown (``cut_motor``)."""
    t_b = rocket.burn_time_s
    if rocket.motor is None or rocket.staged or not fall.time_s < t_b:
        return fall
    try:
        x_b = powered.propagate(fall.time_s, fall.state.vector, t_b)
        predicted = compute_fall(rocket, env, TrackState.from_vector(t_b, x_b))
    except (FlightError, ValueError, RuntimeError) as exc:
        return replace(fall, reason=(fall.reason + "; " if fall.reason else "")
                       + f"no burnout fall predicted: {exc}")
    return replace(fall, burnout=replace(predicted, predicted_from_s=fall.time_s))


@dataclass(frozen=True)
class PlanInfo:
    """What the tracker needs of the plan flown in the kernel (the plan itself, about
    2 MB of trajectories, stays there): its version (one more at each flight of it),
    whether it flew (``reason``: why not), and the tracked body after its separation
    (None: no body of that name in the plan)."""

    version: int
    ok: bool
    reason: str
    separated: SeparatedBody | None
    compute_s: float


@dataclass(frozen=True)
class SpreadStep:
    """One draw of the fall model's spread: ``done`` when it was the last of a spread
    (``spread`` then the spread, or None with fewer than 3 of its draws landed), or when
    the draw failed (``error``: why; the spread then starts again)."""

    done: bool
    spread: FallSpread | None = None
    error: str = ""


class FallKernel:
    """The worker's computations and their state (docs/tracking.md, sections 5, 9, 10)."""

    def __init__(self, rocket: Rocket, tracked_body: str, spread_draws: int = SPREAD_DRAWS,
                 spread_seed: int = 0) -> None:
        self.rocket, self.tracked_body = rocket, tracked_body
        self.env: Environment | None = None
        self.setting: tuple[float, float] | None = None
        self.acc = SpreadAccumulator(n=spread_draws, seed=spread_seed)
        self._plan: PlannedSequence | None = None
        self._info: PlanInfo | None = None
        self._version = 0
        self._powered: PointMassModel | None = None   # the process model under thrust

    def configure(self, env: Environment, setting: tuple[float, float]) -> None:
        """The environment and the launcher setting (elevation, azimuth, deg) of what
        follows; a change of either drops the plan (flown again when next asked)."""
        setting = (float(setting[0]), float(setting[1]))
        if env is not self.env or setting != self.setting:
            self.env, self.setting, self._info, self._plan = env, setting, None, None
            self._powered = None

    def _env(self) -> Environment:
        if self.env is None or self.setting is None:
            raise RuntimeError("the kernel has no environment yet (configure first)")
        return self.env

    def plan_info(self) -> PlanInfo:
        """The nominal mission at the setting in the environment, flown once each."""
        if self._info is not None:
            return self._info
        from sounding_ros.sim.mission import simulate_mission
        env = self._env()
        assert self.setting is not None
        t0 = time.perf_counter()
        self._version += 1
        try:
            mission = simulate_mission(self.rocket, env, elevation_deg=self.setting[0],
                                       azimuth_deg=self.setting[1])
            plan = PlannedSequence.of(mission)
            body = plan.separated_body(self.rocket, self.tracked_body)
        except Exception as exc:  # noqa: BLE001 - said (PlanInfo.reason), kept till a change
            self._plan = None
            why = str(exc) if isinstance(exc, (FlightError, ConfigError, ValueError,
                                               RuntimeError)) else repr(exc)
            self._info = PlanInfo(self._version, False, why, None,
                                  time.perf_counter() - t0)
            return self._info
        self._plan = plan
        self._info = PlanInfo(self._version, True, "", body, time.perf_counter() - t0)
        return self._info

    def _fly(self, separated: str | None) -> Callable[[Rocket, Environment, TrackState],
                                                        ImpactPoint] | None:
        """The tracked body's planned descent after its separation (None: the vehicle's
        fall with the motor cut; also when there is no plan to follow)."""
        if separated is None:
            return None
        if self._info is None:          # dropped by a new environment or setting
            self.plan_info()
        if self._plan is None:
            return None
        plan = self._plan
        return lambda rocket, env, s: separated_iip(rocket, plan, separated, s, env)

    def fall(self, state: TrackState, separated: str | None = None) -> DragFall:
        """The fall of ``state`` (``separated``: the body flown, after its separation);
        of a state under thrust, with the fall of its predicted burnout state."""
        env = self._env()
        fly = self._fly(separated)
        fall = compute_fall(self.rocket, env, state,
                            None if fly is None else (lambda s: fly(self.rocket, env, s)))
        if separated is not None:
            return fall
        if self._powered is None or self._powered.env is not env:
            self._powered = PointMassModel.of(self.rocket, env, launcher_deg=self.setting)
        return with_burnout(self.rocket, env, fall, self._powered)

    def spread_draw(self, fall: DragFall, separated: str | None = None) -> SpreadStep:
        """The next draw of the spread about ``fall`` (flown from its state)."""
        env, fly = self._env(), self._fly(separated)
        try:
            sp = self.acc.add(self.rocket, fall.state, env, fall.drag,
                              None if fly is None else (
                                  lambda r, e: fly(r, e, fall.state)))
        except Exception as exc:  # noqa: BLE001 - said by the caller, the kernel goes on
            self.acc.restart()
            return SpreadStep(True, None, repr(exc))
        return SpreadStep(self.acc.next_draw == 0, sp)

    def restart_spread(self) -> None:
        self.acc.restart()

    def forecast(self, state: TrackState,
                 previous: LandingForecast | None = None) -> LandingForecast | None:
        """Each body's landing from ``state`` under the plan (None: no plan flew);
        ``previous``: the last forecast, what the bodies not flown keep (the caller's:
        it outlives a kernel process that died)."""
        info = self.plan_info()
        if not info.ok or self._plan is None:
            return None
        return forecast_landings(self.rocket, self._env(), state, self._plan,
                                 previous=previous, tracked_body=self.tracked_body)


class KernelError(RuntimeError):
    """A call that raised in the kernel's process (its type and text)."""


class KernelDied(RuntimeError):
    """The kernel's process is gone (its exit code said); the next call starts one."""


class LocalKernel:
    """A :class:`FallKernel` called in this process (an error raised in it comes back
    as :class:`KernelError`, as from the process)."""

    process_id: int | None = None

    def __init__(self, rocket: Rocket, tracked_body: str, **kw: Any) -> None:
        self.kernel = FallKernel(rocket, tracked_body, **kw)
        self.starts = 1

    def call(self, name: str, *args: Any) -> Any:
        try:
            return getattr(self.kernel, name)(*args)
        except Exception as exc:  # noqa: BLE001 - the call's error, named
            raise KernelError(f"{type(exc).__name__}: {exc}") from exc

    def close(self) -> None:
        pass


def _serve(conn, rocket: Rocket, tracked_body: str, kw: dict) -> None:
    """The child's loop: one call at a time, its value or its error sent back; ends
    when the parent closes its end (or dies: the pipe reads end of file)."""
    # the parent's process group gets the terminal's and the launcher's SIGINT: the
    # child ends with its parent, not on its own
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    kernel = FallKernel(rocket, tracked_body, **kw)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        name, args = msg
        try:
            reply = ("ok", getattr(kernel, name)(*args))
        except Exception as exc:  # noqa: BLE001 - sent back as the call's error
            reply = ("error", f"{type(exc).__name__}: {exc}")
        try:
            conn.send(reply)
        except (BrokenPipeError, EOFError, OSError):
            return
        except Exception as exc:  # noqa: BLE001 - a reply that cannot be pickled
            try:
                conn.send(("error", f"the reply to {name} could not be sent: {exc!r}"))
            except Exception:  # noqa: BLE001 - the pipe is gone
                return


class KernelProcess:
    """A :class:`FallKernel` in a spawned child process (spawned: a fork of a process
    with DDS threads running is unsafe), called over a pipe, one call at a time (the
    tracker's worker thread is its one caller)."""

    #: how often a call waiting for its answer looks whether the child still lives, s
    POLL_S = 0.5

    def __init__(self, rocket: Rocket, tracked_body: str, **kw: Any) -> None:
        self._args = (rocket, tracked_body, dict(kw))
        self._ctx = multiprocessing.get_context("spawn")
        self._proc: Any = None
        self._conn: Any = None
        self._closed = False
        self._lock = threading.Lock()        # start, death and close, one at a time
        self.starts = 0
        self._start()

    @property
    def process_id(self) -> int | None:
        return None if self._proc is None else self._proc.pid

    def local(self) -> LocalKernel:
        """A kernel of the same arguments in this process (the fallback of a child
        that keeps dying)."""
        return LocalKernel(self._args[0], self._args[1], **self._args[2])

    def _start(self) -> None:
        parent, child = self._ctx.Pipe()
        proc = self._ctx.Process(target=_serve, args=(child, *self._args),
                                 name="tracker_kernel", daemon=True)
        proc.start()
        child.close()
        self._proc, self._conn = proc, parent
        self.starts += 1

    def _died(self, proc: Any, conn: Any) -> KernelDied:
        """The child ``proc`` is gone (or its pipe is): made sure of, its exit code."""
        proc.join(timeout=5.0)
        if proc.is_alive():                 # its pipe broke, the child lives on: ended
            proc.kill()
            proc.join(timeout=5.0)
        with self._lock:
            try:
                conn.close()
            except OSError:
                pass
            if self._proc is proc:
                self._proc = self._conn = None
        if self._closed:
            return KernelDied("the tracker's kernel process was closed")
        return KernelDied(f"the tracker's kernel process (pid {proc.pid}) died, exit "
                          f"code {proc.exitcode}; started again at the next call")

    def call(self, name: str, *args: Any) -> Any:
        with self._lock:
            if self._closed:
                raise KernelDied("the tracker's kernel process was closed")
            if self._proc is None:
                self._start()
            proc, conn = self._proc, self._conn
        try:
            conn.send((name, args))
            while not conn.poll(self.POLL_S):
                if not proc.is_alive():
                    raise self._died(proc, conn)
            status, value = conn.recv()
        except (EOFError, OSError) as exc:       # a broken pipe, or closed meanwhile
            raise self._died(proc, conn) from exc
        if status == "error":
            raise KernelError(value)
        return value

    def close(self) -> None:
        """End the child (it ends on the pipe's end of file; killed if it does not);
        no call starts another after it."""
        with self._lock:
            self._closed = True
            proc, conn = self._proc, self._conn
            self._proc = self._conn = None
        if proc is None:
            return
        try:
            conn.send(None)
        except OSError:
            pass
        proc.join(timeout=5.0)
        if proc.is_alive():
            proc.kill()
            proc.join(timeout=5.0)
        try:
            conn.close()
        except OSError:
            pass
