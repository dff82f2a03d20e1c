"""How far the fall with drag may land from the IIP the tracker predicts: the spread of
the fall's own model, from the range's uncertainty model (issue 28; docs/tracking.md,
section 5).

The IIP ellipse from the state covariance alone (J P J^T) says how well the state is
known, not how well the fall is: the vehicle's drag, mass and the wind below it are the
a-priori model's. In a rehearsal whose true flight is one draw of config/uncertainty.yaml
that ellipse held the true IIP 0.4 % of the time (3 sigma, 1,673 IIPs). The spread
flies the same fall from the same state again for ``n`` draws of the uncertainty
model's fall inputs (``FALL_INPUTS``: mass, aerodynamics; the wind's forecast error and
its correlated layer perturbations, exactly as the dispersion draws them) and takes the
second moment of their impacts about the predicted one: the model's error covariance,
added to J P J^T. The draws are seeded, the same at every state (common random
numbers: the spread changes with the state, not with the dice).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sounding_ros.env.environment import Environment
from sounding_ros.errors import FlightError
from sounding_ros.planning.dispersion.sampling import (
    perturb_rocket,
    perturbed_wind,
    sample_draws,
)
from sounding_ros.planning.dispersion.uncertainty import UncertaintyModel
from sounding_ros.tracking.iip import ImpactPoint, TrackState, drag_iip, impact_offset_en
from sounding_ros.vehicle.rocket import Rocket

__all__ = ["FALL_INPUTS", "SPREAD_DRAWS", "FallSpread", "fall_spread",
           "SpreadAccumulator"]

#: the uncertainty model's inputs that act on a fall with the thrust cut (the motor's
#: and the launcher's act before; the wind's two are drawn apart, below)
FALL_INPUTS = ("mass.liftoff_mass_scale", "aerodynamics.axial_force_scale",
               "aerodynamics.normal_force_scale", "aerodynamics.cp_shift_calibers")
#: draws of a spread (assumed: 16 falls, about 1 s of the worker; the second moment of
#: 16 draws has 16 degrees of freedom, its variances within -40 %/+70 % at 90 %)
SPREAD_DRAWS = 16


@dataclass(frozen=True)
class FallSpread:
    """The fall model's error covariance at the state of ``time_s``: east/north at the
    predicted IIP (m^2, its local axes), from ``draws`` falls (``failed`` more did not
    land: said in ``reason``)."""

    time_s: float
    covariance_en_m2: np.ndarray
    draws: int
    failed: int
    reason: str
    compute_s: float


class SpreadAccumulator:
    """A spread flown one draw at a time (the tracker's worker adds one after each of
    its falls, so that the 16 falls of a spread never hold up the next IIP with drag:
    done at once, they stalled it for 0.3-1 s, tens of seconds of flight at 20x).
    Each draw's offset is from the IIP of the state it was flown from; the spread is
    the offsets' second moment, of the states of the last ``n`` falls."""

    def __init__(self, model: UncertaintyModel | None = None, n: int = SPREAD_DRAWS,
                 seed: int = 0) -> None:
        self.model = model or UncertaintyModel.default()
        self.n, self.seed = int(n), int(seed)
        self._draws: tuple | None = None            # (env, grid, values, de, dn)
        self.offsets: list[np.ndarray] = []
        self.failed = 0
        self.next_draw = 0
        self.compute_s = 0.0

    def _drawn(self, env: Environment):
        if self._draws is None or self._draws[0] is not env:
            grid = self.model.wind.grid(env)
            values_a, de, dn, _ = sample_draws(self.model, self.seed, self.n, grid)
            self._draws = (env, grid, values_a, de, dn)
        return self._draws

    def add(self, rocket: Rocket, state: TrackState, env: Environment,
            predicted: ImpactPoint,
            fly: Callable[[Rocket, Environment], ImpactPoint] | None = None
            ) -> FallSpread | None:
        """Fly the next draw from ``state``; the spread when the ``n``-th is in (the
        accumulator then starts again), else None."""
        t0 = time.perf_counter()
        if predicted.ok:
            _, grid, values_a, de, dn = self._drawn(env)
            i = self.next_draw
            values = {k: float(values_a[k][i]) for k in FALL_INPUTS if k in values_a}
            scale = float(values_a["wind.forecast_error_scale"][i]) \
                if "wind.forecast_error_scale" in values_a else 1.0
            env_i = env.with_wind(perturbed_wind(env, grid, scale, de[i], dn[i], i))
            try:
                drawn = perturb_rocket(rocket, values)
                p = drag_iip(drawn, state, env_i) if fly is None else fly(drawn, env_i)
            except (FlightError, ValueError, RuntimeError):
                p = None
            if p is None or not p.ok:
                self.failed += 1
            else:
                self.offsets.append(impact_offset_en(env, p, predicted,
                                                     float(env.site.altitude_m)))
        self.next_draw += 1
        self.compute_s += time.perf_counter() - t0
        if self.next_draw < self.n:
            return None
        out = self._spread(state.time_s)
        self.offsets, self.failed, self.next_draw, self.compute_s = [], 0, 0, 0.0
        return out

    def restart(self) -> None:
        """Drop the draws so far (the fall changed: another body, a lost track)."""
        self.offsets, self.failed, self.next_draw, self.compute_s = [], 0, 0, 0.0

    def _spread(self, time_s: float) -> FallSpread | None:
        if len(self.offsets) < 3:
            return None
        d = np.asarray(self.offsets)
        cov = d.T @ d / d.shape[0]          # about the prediction: its bias counts
        reason = "" if not self.failed else (
            f"{self.failed} of {self.n} draws did not land: the spread of the "
            f"{len(self.offsets)} that did")
        return FallSpread(time_s, 0.5 * (cov + cov.T), len(self.offsets), self.failed,
                          reason, self.compute_s)


def fall_spread(rocket: Rocket, state: TrackState, env: Environment,
                predicted: ImpactPoint, *, model: UncertaintyModel | None = None,
                n: int = SPREAD_DRAWS, seed: int = 0,
                fly: Callable[[Rocket, Environment], ImpactPoint] | None = None
                ) -> FallSpread | None:
    """The spread of the fall with drag about ``predicted``, all its draws from one
    state (module notes).

    Parameters
    ----------
    rocket : Rocket
        The tracked vehicle as the IIP flies it (its motor cut at the state's time).
    state : TrackState
        The state the IIP was flown from.
    env : Environment
        The environment it was flown in (its wind perturbed by the draws).
    predicted : ImpactPoint
        The IIP with drag of that state (``drag_iip``), ok.
    model : UncertaintyModel, optional
        The range's uncertainty model (default: config/uncertainty.yaml).
    n : int, default SPREAD_DRAWS
        The number of draws.
    seed : int, default 0
        The draws' seed (the same at every state).
    fly : callable, optional
        ``fly(rocket, env)``: the IIP of the state with a drawn rocket and wind
        (default: ``drag_iip``; after the separation, the tracked body's fall).

    Returns
    -------
    FallSpread or None
        None when fewer than 3 draws landed (no covariance from them).
    """
    if not predicted.ok:
        return None
    acc = SpreadAccumulator(model, n, seed)
    for _ in range(int(n)):
        out = acc.add(rocket, state, env, predicted, fly)
    return out
