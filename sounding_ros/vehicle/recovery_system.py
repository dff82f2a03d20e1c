"""The recovery system as data: separation plan, parachute, sonde (paper eqs 23-25)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from sounding_ros.config import Section


SEPARATION_TRIGGERS = ("dynamic_pressure", "altitude", "time", "apogee")


@dataclass(frozen=True)
class Separation:
    trigger: str = "dynamic_pressure"      # dynamic_pressure | altitude | time | apogee
    value: float = 10.0                    # Pa, m (above MSL) or s
    relative_velocity_mps: float = 10.0    # sonde away from the rocket, along the axis

    def __post_init__(self) -> None:
        if self.trigger not in SEPARATION_TRIGGERS:
            raise ValueError(f"separation trigger {self.trigger!r}: must be one of "
                             f"{', '.join(SEPARATION_TRIGGERS)}")
        v = float(self.value)
        if self.trigger in ("dynamic_pressure", "time") and not (math.isfinite(v)
                                                                 and v > 0.0):
            unit = "Pa" if self.trigger == "dynamic_pressure" else "s"
            raise ValueError(f"separation {self.trigger} = {self.value!r} {unit}: must be "
                             "a positive number")
        if self.trigger == "altitude" and not math.isfinite(v):
            raise ValueError(f"separation altitude = {self.value!r} m: must be finite")
        if not (math.isfinite(self.relative_velocity_mps)
                and self.relative_velocity_mps >= 0.0):
            raise ValueError(f"separation relative_velocity_mps = "
                             f"{self.relative_velocity_mps!r}: must be >= 0")


@dataclass(frozen=True)
class Parachute:
    """Main canopy, its lines and the pilot chute (paper eqs 9-15, 23-25)."""

    nominal_diameter_m: float = 5.0        # D0
    drag_coefficient: float = 0.75         # C_D0 on the nominal area pi D0^2/4
    pack_mass_kg: float = 0.35             # m_b: canopy, lines and pilot chute, packed
    line_length_m: float = 8.0             # cord + canopy drawn out until line stretch
    line_density_kgpm: float = 0.02        # rho_l
    pilot_drag_area_m2: float = 0.05       # C_b S_b, open from the start (assumption 1)
    fill_constant: float = 6.0             # alpha of eq 13-14: t_m = alpha D0 / v_L
    inflation_index: float = 2.0           # n of eq 15
    k_s: float = 1.0 / 12.0                # drag correction of eq 23, 1/16 .. 1/10
    reefing: tuple[tuple[float, float], ...] = ()   # (drag-area ratio, disreef time s)

    @property
    def drag_area_m2(self) -> float:
        """(CA)_s: the fully inflated drag area."""
        return self.drag_coefficient * math.pi * self.nominal_diameter_m ** 2 / 4.0


@dataclass(frozen=True)
class RecoverySystem:
    separation: Separation = field(default_factory=Separation)
    parachute: Parachute = field(default_factory=Parachute)
    sonde_mass_kg: float = 0.8
    sonde_drag_area_m2: float = 0.012      # C_f S_f
    motor_tumbling_drag_area_m2: float = 0.4

    @property
    def system_mass_kg(self) -> float:
        return self.sonde_mass_kg + self.parachute.pack_mass_kg


def q_min_pa(rec: RecoverySystem, g_mps2: float = 9.80665) -> float:
    """Minimum dynamic pressure for full inflation, eq 25: G_s / (k_s (CA)_s)."""
    return rec.system_mass_kg * g_mps2 / (rec.parachute.k_s * rec.parachute.drag_area_m2)


def v_min_mps(rec: RecoverySystem, rho_kgpm3: float, g_mps2: float = 9.80665) -> float:
    """Minimum speed for full inflation at density rho, eq 24."""
    return math.sqrt(2.0 * q_min_pa(rec, g_mps2) / rho_kgpm3)


def recovery_from_section(sec: Section) -> RecoverySystem:
    from sounding_ros.vehicle.recovery_system import SEPARATION_TRIGGERS
    ss = sec.section("separation", {})
    trig = ss.str("trigger", "dynamic_pressure", choices=SEPARATION_TRIGGERS)
    sep = Separation(trigger=trig,
                     value=ss.float("value", 10.0 if trig != "apogee" else 0.0, min=0.0),
                     relative_velocity_mps=ss.float("relative_velocity_mps", 10.0,
                                                    min=0.0, max=100.0))
    ss.finish()
    ps = sec.section("parachute", {})
    reef = []
    for r in ps.sections("reefing", []):
        reef.append((r.float("drag_area_ratio", gt=0.0, lt=1.0),
                     r.float("disreef_time_s", gt=0.0)))
        r.finish()
    para = Parachute(
        nominal_diameter_m=ps.float("nominal_diameter_m", 5.0, gt=0.0, max=100.0),
        drag_coefficient=ps.float("drag_coefficient", 0.75, gt=0.0, max=3.0),
        pack_mass_kg=ps.float("pack_mass_kg", 0.35, gt=0.0),
        line_length_m=ps.float("line_length_m", 8.0, gt=0.0),
        line_density_kgpm=ps.float("line_density_kgpm", 0.02, min=0.0),
        pilot_drag_area_m2=ps.float("pilot_drag_area_m2", 0.05, gt=0.0),
        fill_constant=ps.float("fill_constant", 6.0, gt=0.0),
        inflation_index=ps.float("inflation_index", 2.0, gt=0.0, max=10.0),
        k_s=ps.float("k_s", 1.0 / 12.0, min=1.0 / 16.0, max=1.0 / 10.0),
        reefing=tuple(sorted(reef, key=lambda x: x[1])))
    if para.line_density_kgpm * para.line_length_m >= para.pack_mass_kg:
        raise ps.error("line_density_kgpm", "the drawn-out cord (line_density_kgpm x "
                       "line_length_m) must weigh less than the pack",
                       para.line_density_kgpm)
    ps.finish()
    rec = RecoverySystem(
        separation=sep, parachute=para,
        sonde_mass_kg=sec.float("sonde_mass_kg", 0.8, gt=0.0),
        sonde_drag_area_m2=sec.float("sonde_drag_area_m2", 0.012, min=0.0),
        motor_tumbling_drag_area_m2=sec.float("motor_tumbling_drag_area_m2", 0.4, gt=0.0))
    sec.finish()
    return rec


SEPARATION_TRIGGERS = ("dynamic_pressure", "altitude", "time", "apogee")
