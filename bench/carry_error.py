"""Where the carry's own error comes from (tracker_core.carry_sigma; docs/tracking.md,
section 9): the fall of a state (or, under thrust, of its predicted burnout state)
carried along its coast to the true state of a dispersed flight, against the fall of
that true state itself, with the error's ratio to the assumed 1 sigma (the drag's share
of the fall times the vacuum IIP's change carried).

Each row: a draw (seed, the launcher setting), the fall's time t_w, the drag's share k,
and for carries of 1, 5 and 15 s: |dV| (m), the error (m) and error / (k |dV|).

    .venv/bin/python bench/carry_error.py
"""

from __future__ import annotations

import numpy as np

from sounding_ros.env.site import LaunchSite
from sounding_ros.io.winds import load_environment
from sounding_ros.ros.tracker_core import carry_sigma
from sounding_ros.tracking.filter import PointMassModel
from sounding_ros.tracking.iip import TrackState, cut_motor, drag_iip, vacuum_iip
from sounding_ros.tracking.truth import true_flight
from sounding_ros.tracking.worker_kernel import DragFall
from sounding_ros.vehicle.rocket import load_rocket

#: the draws: seed, elevation, azimuth (deg); any others will do
DRAWS = ((1, 80.0, 30.0), (2, 79.0, 12.0), (3, 82.0, 200.0))
FALL_TIMES_S = (3.0, 8.0, 11.0, 16.0, 25.0, 40.0)
CARRIES_S = (1.0, 5.0, 15.0)
#: the point-mass coast's own error against the 6-DoF truth, whatever the carry
#: (docs/tracking.md, section 4: 0.1-25 m of a 62 km range)
MODEL_ERROR_M = 25.0


def _en(p) -> np.ndarray:
    return np.array([p.east_m, p.north_m])


def main() -> None:
    rocket = load_rocket("paper")
    env = load_environment("profile_a", LaunchSite.default())
    t_b = rocket.burn_time_s
    worst = 0.0
    for seed, el, az in DRAWS:
        truth = true_flight(rocket, env, elevation_deg=el, azimuth_deg=az, seed=seed)

        def state(t: float) -> TrackState:
            p, v = truth.history.state_at([t])
            return TrackState(t, tuple(p[0]), tuple(v[0]))
        powered = PointMassModel.of(rocket, env, launcher_deg=(el, az))
        for t_w in FALL_TIMES_S:
            s0 = state(t_w)
            if t_w < t_b:           # the worker's burnout state, as with_burnout
                s0 = TrackState.from_vector(t_b, powered.propagate(t_w, s0.vector, t_b))
            v0 = vacuum_iip(s0, env, j2=False)
            fall = DragFall(s0, drag_iip(rocket, s0, env), v0, v0, None)
            coast = PointMassModel.of(cut_motor(rocket, s0.time_s), env)
            cells = []
            for dt in CARRIES_S:
                t = s0.time_s + dt
                s = state(t)
                x_c = TrackState.from_vector(t, coast.propagate(s0.time_s, s0.vector, t))
                d_v = _en(vacuum_iip(s, env, j2=False)) - _en(vacuum_iip(x_c, env, j2=False))
                err = float(np.linalg.norm(_en(fall.drag) + d_v
                                           - _en(drag_iip(rocket, s, env))))
                sig = carry_sigma(fall, d_v)
                ratio = err / sig if sig > 0 else float("inf")
                if err > MODEL_ERROR_M:
                    worst = max(worst, ratio)
                cells.append(f"{dt:3.0f} s: |dV| {np.linalg.norm(d_v):5.0f} m, error "
                             f"{err:5.0f} m, ratio {ratio:5.2f}")
            k = carry_sigma(fall, np.array([1.0, 0.0]))
            print(f"seed {seed} t_w {t_w:4.1f} s k {k:.3f} | " + " | ".join(cells))
    print(f"largest ratio where the error is over the model's own {MODEL_ERROR_M:g} m: "
          f"{worst:.2f}")


if __name__ == "__main__":
    main()
