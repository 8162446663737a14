"""Energy and battery-drop model of the wheel speeds (docs/reference-model.md §4, a
documented choice).

Per physics step, each side's drive force is what it takes to move half the robot along the
wheel-speed profile, plus rolling resistance, plus its share of the skid-steer turning
resistance (the Koala is a six-wheel skid-steer robot, so turning scrubs the wheels
sideways; standard skid-steer model: resisting yaw moment M = μ_t·m·g·L/4 for wheelbase L):

    F_side = (m/2)·a_side + μ_r·(m/2)·g·sgn(v_side) ± (M/track)·tanh(ω/ω_ref)

(+ for the right side, − for the left, ω the yaw rate from the wheel speeds).  Electrical
power drawn from the pack:

    P = P_idle + Σ_sides [ max(0, F·v)/η + k_cu·F² ]

(mechanical power through the drive efficiency η — braking is not regenerated — plus
copper loss ∝ current² ∝ force²).  So accelerations cost through m·a (twice: mechanical
and I²R), stop-start rotation costs through both the accelerations and the turning
resistance, and standing still costs the idle power.  Energy E = ∫P dt in joules.

The idle share (P_idle·t) and the motion share (everything else) are kept apart:
``idle_j`` and ``motion_j``, so "uses less energy" can be told from "takes less time".

Battery drop: the charge drawn, Q = E / V_nom, lowers the open-circuit voltage linearly at
the initial slope of a fresh NiMH pack: ΔV = (Q / capacity) · slope.  All parameters are
``BatteryConfig`` fields, overridable per scenario (``[battery]``) and reported with results.
"""

from __future__ import annotations

import math

from fbdsl.sim.scenario import BatteryConfig

G = 9.81


class Battery:
    """Accumulates energy over a run from the wheel speeds and accelerations."""

    def __init__(self, cfg: BatteryConfig, mass_kg: float, track_mm: float) -> None:
        self.cfg = cfg
        self.mass = mass_kg
        self.track = track_mm / 1000.0
        self.energy_j = 0.0
        self.idle_j = 0.0
        self.turn_moment = cfg.turn_coeff * mass_kg * G * (cfg.wheelbase_mm / 1000.0) / 4.0

    def step(self, wheels_mm_s: tuple[float, float] | list[float],
             accel_mm_s2: tuple[float, float] | list[float], dt: float) -> None:
        """Charge one step of ``dt`` seconds at the given wheel speeds and accelerations."""
        cfg = self.cfg
        v_left, v_right = wheels_mm_s[0] / 1000.0, wheels_mm_s[1] / 1000.0
        omega = (v_right - v_left) / self.track
        turn = self.turn_moment / self.track * math.tanh(omega / cfg.turn_omega_ref_rad_s)
        power = cfg.idle_power_w
        half = 0.5 * self.mass
        for v, a, sign in ((v_left, accel_mm_s2[0] / 1000.0, -1.0),
                           (v_right, accel_mm_s2[1] / 1000.0, 1.0)):
            roll = cfg.rolling_coeff * half * G * math.tanh(v / 0.005)
            force = half * a + roll + sign * turn
            power += max(0.0, force * v) / cfg.drive_efficiency + cfg.copper_w_per_n2 * force**2
        self.energy_j += power * dt
        self.idle_j += cfg.idle_power_w * dt

    @property
    def motion_j(self) -> float:
        """Energy drawn above the idle power: the drives' share."""
        return self.energy_j - self.idle_j

    def drop_for(self, energy_j: float) -> float:
        """Fall of the pack's open-circuit voltage for ``energy_j`` drawn."""
        cfg = self.cfg
        charge_ah = energy_j / cfg.voltage_v / 3600.0
        return charge_ah / cfg.capacity_ah * cfg.soc_slope_mv

    @property
    def drop_mv(self) -> float:
        """Fall of the pack's open-circuit voltage for the energy drawn so far."""
        return self.drop_for(self.energy_j)
