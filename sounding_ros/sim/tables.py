"""The tables the compiled kernels read, built from values by pure functions and
cached under the content hash of what they depend on (``sounding_ros.fingerprint``).

One copy of each builder serves every phase and body: the rocket's burn table (mass,
centre of mass, thrust, inertia against time) and the atmosphere table. The wind table
is the environment's (``Environment.wind_table``: it carries the above-top policy).
"""

from __future__ import annotations

import threading

import numpy as np

from sounding_ros.env.atmosphere import Atmosphere
from sounding_ros.fingerprint import fingerprint
from sounding_ros.sim.kernels import core
from sounding_ros.vehicle.rocket import MassProperties, Motor, mass_state, stack_mass_state

__all__ = ["burn_table", "stack_burn_table", "atmosphere_table"]

_LOCK = threading.Lock()
_BURN: dict[str, tuple[np.ndarray, np.ndarray]] = {}
_ATM: dict[str, tuple[np.ndarray, float, float]] = {}


def _read_only(a: np.ndarray) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=float)
    arr.setflags(write=False)
    return arr


def _remember(cache: dict, key: str, value, limit: int):
    with _LOCK:
        if len(cache) >= limit:
            cache.pop(next(iter(cache)))
        cache[key] = value
    return value


def burn_table(motor: Motor | None, mass: MassProperties) -> tuple[np.ndarray, np.ndarray]:
    """(time (n,), table (n, N_BURN)): mass, CM, test-stand thrust, inertia and its
    inverse through the burn, on the motor's points plus 801 even steps (the mass flow
    follows the thrust curve exactly: ``Motor.impulse_fraction``)."""
    key = fingerprint((motor, mass))
    hit = _BURN.get(key)
    if hit is not None:
        return hit
    if motor is None:
        t = np.array([0.0])
        thrust = np.zeros(1)
    else:
        fine = np.linspace(0.0, motor.burn_time_s, 801)
        t = np.unique(np.concatenate([motor.time_s, fine]))
        thrust = np.interp(t, motor.time_s, motor.thrust_n)
    m, cm, inertia = mass_state(motor, mass, t)
    tab = np.empty((t.size, core.N_BURN))
    tab[:, core.BURN_MASS] = m
    tab[:, core.BURN_XCM] = cm
    tab[:, core.BURN_THRUST] = thrust
    tab[:, core.BURN_I:core.BURN_I + 9] = inertia.reshape(-1, 9)
    tab[:, core.BURN_IINV:core.BURN_IINV + 9] = _inverse_3x3(inertia).reshape(-1, 9)
    return _remember(_BURN, key, (_read_only(t), _read_only(tab)), 64)


def _inverse_3x3(a: np.ndarray) -> np.ndarray:
    """The inverses of a stack (n, 3, 3) of inertia tensors, by their adjugates (numpy's
    batched inverse took 0.4 ms for a burn table's 810, a fortieth of a dispersion
    sample); a singular one raises as np.linalg.inv does."""
    c = np.empty_like(a)
    c[:, 0, 0] = a[:, 1, 1] * a[:, 2, 2] - a[:, 1, 2] * a[:, 2, 1]
    c[:, 0, 1] = a[:, 0, 2] * a[:, 2, 1] - a[:, 0, 1] * a[:, 2, 2]
    c[:, 0, 2] = a[:, 0, 1] * a[:, 1, 2] - a[:, 0, 2] * a[:, 1, 1]
    c[:, 1, 0] = a[:, 1, 2] * a[:, 2, 0] - a[:, 1, 0] * a[:, 2, 2]
    c[:, 1, 1] = a[:, 0, 0] * a[:, 2, 2] - a[:, 0, 2] * a[:, 2, 0]
    c[:, 1, 2] = a[:, 0, 2] * a[:, 1, 0] - a[:, 0, 0] * a[:, 1, 2]
    c[:, 2, 0] = a[:, 1, 0] * a[:, 2, 1] - a[:, 1, 1] * a[:, 2, 0]
    c[:, 2, 1] = a[:, 0, 1] * a[:, 2, 0] - a[:, 0, 0] * a[:, 2, 1]
    c[:, 2, 2] = a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]
    det = np.einsum("ij,ij->i", a[:, 0, :], c[:, :, 0])
    scale = np.max(np.abs(a.reshape(len(a), -1)), axis=1) ** 3
    if np.any(~(np.abs(det) > 1e-14 * scale)):
        raise np.linalg.LinAlgError("Singular matrix: an inertia tensor of the burn table")
    return c / det[:, None, None]


def stack_burn_table(motor: Motor, parts) -> tuple[np.ndarray, np.ndarray]:
    """The burn table of a stack (``sounding_ros.vehicle.stages.stack_mass_state``): the
    burning ``motor`` (its times since its own ignition: the kernels read the table at
    t - ``core.PAR_TIGN``) and ``parts``, each stage's
    (motor or None, MassProperties), composed exactly at each point: the motor's points
    plus 801 even steps through its burn."""
    key = fingerprint(("stack", motor, tuple(parts)))
    hit = _BURN.get(key)
    if hit is not None:
        return hit
    fine = np.linspace(0.0, motor.burn_time_s, 801)
    t = np.unique(np.concatenate([[0.0], motor.time_s, fine]))
    m, cm, inertia = stack_mass_state(parts, t)
    tab = np.empty((t.size, core.N_BURN))
    tab[:, core.BURN_MASS] = m
    tab[:, core.BURN_XCM] = cm
    tab[:, core.BURN_THRUST] = np.interp(t, motor.time_s, motor.thrust_n)
    tab[:, core.BURN_I:core.BURN_I + 9] = inertia.reshape(-1, 9)
    tab[:, core.BURN_IINV:core.BURN_IINV + 9] = _inverse_3x3(inertia).reshape(-1, 9)
    return _remember(_BURN, key, (_read_only(t), _read_only(tab)), 64)


def atmosphere_table(atm: Atmosphere | None = None) -> tuple[np.ndarray, float, float]:
    """(table (5, n) rows T, ln p, ln rho, a, mu (``core.ATM_*``), h0_m, step_m) of
    ``atm`` (US 1976 when None) on its uniform grid."""
    atm = atm or Atmosphere.standard()
    key = fingerprint(atm)
    hit = _ATM.get(key)
    if hit is not None:
        return hit
    tab = atm.table()
    arr = _read_only(np.vstack([tab.temperature_k, tab.log_pressure, tab.log_density,
                                tab.speed_of_sound_mps, tab.dynamic_viscosity_pas]))
    return _remember(_ATM, key, (arr, float(tab.h0_m), float(tab.step_m)), 32)
