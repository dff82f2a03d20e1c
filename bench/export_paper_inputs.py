"""Export the paper rocket's inputs, as our loader reads them, for the RocketPy side.

    .venv/bin/python bench/export_paper_inputs.py [--output build/bench/paper_inputs.json]

RocketPy's venv has neither our package nor PyYAML, so the peer reads this JSON: the
numbers are those of ``load_rocket("paper")`` (config/rockets/paper.yaml), validated.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from sounding_ros.vehicle.rocket import load_rocket  # noqa: E402

DEFAULT_OUT = ROOT / "build" / "bench" / "paper_inputs.json"


def _const(a: np.ndarray, name: str) -> float:
    if not np.allclose(a, a[0]):
        raise SystemExit(f"paper rocket: {name} varies with Mach; the RocketPy model "
                         "takes one value")
    return float(a[0])


def paper_inputs(path: str | Path = "paper") -> dict:
    r = load_rocket(path)
    m, a, rail, mt = r.mass, r.aero, r.rail, r.motor
    i0, i1 = m.inertia_liftoff_kgm2, m.inertia_burnout_kgm2
    if np.any(np.abs(i0 - np.diag(np.diag(i0))) > 0) or mt.misalignment_deg != 0.0:
        raise SystemExit("paper rocket: products of inertia or thrust misalignment are not "
                         "mapped to RocketPy")
    return {
        "name": r.name, "source": r.source,
        "length_m": r.length_m, "diameter_m": r.diameter_m,
        "reference_area_m2": r.reference_area_m2,
        "liftoff_kg": m.mass_liftoff_kg, "burnout_kg": m.mass_burnout_kg,
        "cm_liftoff_from_nose_m": m.cm_liftoff_from_nose_m,
        "cm_burnout_from_nose_m": m.cm_burnout_from_nose_m,
        "inertia_liftoff": {"xx": i0[0, 0], "yy": i0[1, 1], "zz": i0[2, 2]},
        "inertia_burnout": {"xx": i1[0, 0], "yy": i1[1, 1], "zz": i1[2, 2]},
        "motor_time_s": mt.time_s.tolist(), "motor_thrust_n": mt.thrust_n.tolist(),
        "propellant_mass_kg": mt.propellant_mass_kg,
        "test_pressure_pa": mt.test_pressure_pa,
        "nozzle_exit_area_m2": mt.nozzle_exit_area_m2,
        "nozzle_from_nose_m": mt.nozzle_from_nose_m,
        "mach": a.mach.tolist(), "ca_off": (a.axial_power_off * a.axial_scale).tolist(),
        "ca_on": (a.axial_power_on * a.axial_scale).tolist(),
        "cna": a.normal_slope_per_rad.tolist(), "xcp": a.cp_from_nose_m.tolist(),
        "cmq": a.pitch_damping_cmq.tolist(), "clp": a.roll_damping_clp.tolist(),
        "cld": a.roll_forcing_per_rad.tolist(), "fin_cant_deg": a.fin_cant_deg,
        "rail_length_m": rail.length_m,
        # RocketPy's rail exit is its upper button's: our front button
        "front_button_from_nose_m": rail.front_button_from_nose_m,
        "aft_button_from_nose_m": rail.aft_button_from_nose_m,
        "button_offset_m": rail.button_offset_m,
        "friction_coefficient": rail.friction_coefficient,
        "total_impulse_ns": mt.total_impulse_ns,
        "nozzle_radius_m": math.sqrt(mt.nozzle_exit_area_m2 / math.pi),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--output", type=Path, default=DEFAULT_OUT)
    args = ap.parse_args()
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(json.dumps(paper_inputs(), indent=1))
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
