"""Vehicle parameters (SI units), presets and derived figures.

:class:`VehicleParams` describes the single-track ("bicycle") vehicle that
pathbench simulates and that model-based trackers design on. Cornering stiffness
is **per axle** (both tyres of an axle together), which is what the bicycle model
needs; papers that quote it per tyre (e.g. Rajamani's ``C_αf``) use half of it.

Presets
-------
``e2o``
    A compact electric city car like the Mahindra e2o of the paper.
``bmw320i``
    CommonRoad vehicle 2 (BMW 320i), single-track parameters from the CommonRoad
    vehicle models (Althoff, Koschi, Manzinger, IEEE IV 2017).

A vehicle may also be a YAML file: a flat mapping of field names, optionally
``base: <preset>`` to start from a preset (see :func:`load_vehicle`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import Any, Literal

from pathbench.core.config import ParamError, require
from pathbench.core.registry import Registry

G = 9.80665  #: standard gravity [m/s²]

TireModel = Literal["linear", "fiala"]


def _f(default: Any, unit: str, doc: str) -> Any:
    return field(default=default, metadata={"unit": unit, "doc": doc})


@dataclass(frozen=True)
class VehicleParams:
    """Single-track vehicle parameters, SI units.

    Every field can be set in a vehicle YAML file under the same name.

    Examples
    --------
    The e2o preset: 1.958 m wheelbase, 905 kg with the driver, an understeering car
    (K_us > 0 [rad/(m/s²)]) whose characteristic speed is about 26 m/s:

    >>> from pathbench.model.vehicle.params import VEHICLES
    >>> e2o = VEHICLES.get("e2o")
    >>> e2o.wheelbase, e2o.mass
    (1.958, 905.0)
    >>> round(e2o.understeer_gradient, 5), round(e2o.characteristic_speed, 1)
    (0.00283, 26.3)
    """

    name: str = _f("custom", "", "display name")
    mass: float = _f(1500.0, "kg", "total mass including driver and load")
    iz: float = _f(2250.0, "kg m^2", "yaw moment of inertia about the CG")
    lf: float = _f(1.2, "m", "CG to front axle")
    lr: float = _f(1.4, "m", "CG to rear axle")
    cf: float = _f(100_000.0, "N/rad", "front cornering stiffness, per axle")
    cr: float = _f(120_000.0, "N/rad", "rear cornering stiffness, per axle")
    mu: float = _f(1.0, "-", "tyre-road friction coefficient")
    tire: TireModel = _f("fiala", "", "tyre model: linear or fiala (saturating at mu*Fz)")
    max_steer: float = _f(0.6, "rad", "road-wheel steering angle limit")
    max_steer_rate: float = _f(0.5, "rad/s", "road-wheel steering rate limit")
    steer_tau: float = _f(0.1, "s", "steering first-order lag time constant (0 = none)")
    steer_delay: float = _f(0.0, "s", "steering transport delay")
    steer_deadband: float = _f(
        0.0, "rad", "steering deadband: command changes smaller than this are not executed"
    )
    drag_coeff: float = _f(0.4, "N/(m/s)^2", "aerodynamic drag 0.5*rho*c_d*A")
    c_rr: float = _f(0.012, "-", "rolling-resistance coefficient")
    max_drive_force: float = _f(4000.0, "N", "drive force at full throttle (low speed)")
    max_drive_power: float = _f(100_000.0, "W", "drive power limit (force <= P / v)")
    max_brake_force: float = _f(10_000.0, "N", "brake force at full brake")
    powertrain_tau: float = _f(0.2, "s", "powertrain first-order lag time constant (0 = none)")
    track_width: float = _f(1.5, "m", "track width (for plots and turning radius)")

    def __post_init__(self) -> None:
        require(
            self,
            positive=(
                "mass",
                "iz",
                "cf",
                "cr",
                "mu",
                "max_steer",
                "max_steer_rate",
                "max_drive_power",
            ),
            non_negative=(
                "lf",
                "lr",
                "steer_tau",
                "steer_delay",
                "steer_deadband",
                "drag_coeff",
                "c_rr",
                "max_drive_force",
                "max_brake_force",
                "powertrain_tau",
                "track_width",
            ),
        )
        if not self.lf + self.lr > 0:
            raise ParamError("lr", "lf + lr (the wheelbase) must be > 0")
        if self.max_steer >= 0.5 * math.pi:
            raise ParamError("max_steer", f"must be below pi/2 rad, got {self.max_steer}")
        if self.tire not in ("linear", "fiala"):
            raise ParamError("tire", f"unknown tyre model {self.tire!r} (linear, fiala)")

    # ----------------------------------------------------------- derived
    @property
    def wheelbase(self) -> float:
        """Wheelbase L = lf + lr [m]."""
        return self.lf + self.lr

    @property
    def fz_front(self) -> float:
        """Static front axle load m g lr / L [N]."""
        return self.mass * G * self.lr / self.wheelbase

    @property
    def fz_rear(self) -> float:
        """Static rear axle load m g lf / L [N]."""
        return self.mass * G * self.lf / self.wheelbase

    @property
    def understeer_gradient(self) -> float:
        """K_us = m (lr/cf − lf/cr) / L [rad/(m/s²)], per-axle stiffness.

        Rajamani (2012), eq. 3.15 with ``2 C_αf = cf``; steady-state steering
        ``δ = L/R + K_us a_y``. Positive means understeer.
        """
        return self.mass * (self.lr / self.cf - self.lf / self.cr) / self.wheelbase

    @property
    def characteristic_speed(self) -> float | None:
        """sqrt(L / K_us) [m/s] for an understeering car (None otherwise).

        The speed at which the yaw-rate gain r/δ peaks, v / (2 L).
        """
        k = self.understeer_gradient
        return math.sqrt(self.wheelbase / k) if k > 1e-7 else None

    @property
    def critical_speed(self) -> float | None:
        """sqrt(−L / K_us) [m/s] for an oversteering car, where it becomes unstable."""
        k = self.understeer_gradient
        return math.sqrt(-self.wheelbase / k) if k < -1e-7 else None

    @property
    def rear_axle_turn_radius(self) -> float:
        """Smallest kinematic turning radius of the rear-axle centre, L / tan(max_steer) [m]."""
        return self.wheelbase / math.tan(self.max_steer)

    @property
    def turning_radius(self) -> float:
        """Smallest kerb-to-kerb turning radius: the outer front wheel's, L / sin(max_steer)
        + track/2 [m] — the figure manufacturers quote (kinematic, single-track steering)."""
        return self.wheelbase / math.sin(self.max_steer) + 0.5 * self.track_width

    @functools.cached_property
    def top_speed(self) -> float:
        """Highest steady speed on a level road [m/s]: where the full-throttle drive force,
        min(max_drive_force, max_drive_power / v), equals rolling resistance plus drag
        (computed once per vehicle: the fields are frozen)."""
        rolling = self.c_rr * self.mass * G

        def surplus(v: float) -> float:
            drive = min(self.max_drive_force, self.max_drive_power / v)
            return drive - rolling - self.drag_coeff * v * v

        lo, hi = 1e-6, 1.0
        if surplus(lo) <= 0:
            return 0.0
        while surplus(hi) > 0:  # the power limit makes the surplus negative eventually
            lo, hi = hi, 2.0 * hi
        for _ in range(60):  # bisection to ~1e-12 relative
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if surplus(mid) > 0 else (lo, mid)
        return 0.5 * (lo + hi)

    def yaw_rate_gain(self, v: float) -> float:
        """Steady-state yaw-rate gain r/δ = v / (L + K_us v²) [1/s] (Rajamani eq. 3.17)."""
        return v / (self.wheelbase + self.understeer_gradient * v * v)

    def check_speed(self, v: float) -> str | None:
        """Why the car cannot hold ``v`` [m/s] (above its top speed), or None if it can."""
        top = self.top_speed
        if v > top:
            return (
                f"{v * 3.6:g} km/h is above the top speed of vehicle {self.name}, "
                f"{top * 3.6:.1f} km/h (full drive power {self.max_drive_power / 1e3:g} kW "
                f"against drag and rolling resistance)"
            )
        return None

    def derived(self) -> dict[str, tuple[float | None, str, str]]:
        """Derived figures as ``name -> (value, unit, meaning)``, for display."""
        return {
            "wheelbase": (self.wheelbase, "m", "lf + lr"),
            "fz_front": (self.fz_front, "N", "static front axle load"),
            "fz_rear": (self.fz_rear, "N", "static rear axle load"),
            "understeer_gradient": (
                self.understeer_gradient,
                "rad/(m/s^2)",
                "K_us = m (lr/cf - lf/cr) / L",
            ),
            "characteristic_speed": (
                self.characteristic_speed,
                "m/s",
                "sqrt(L / K_us), understeer only",
            ),
            "critical_speed": (self.critical_speed, "m/s", "sqrt(-L / K_us), oversteer only"),
            "turning_radius": (
                self.turning_radius,
                "m",
                "kerb to kerb (outer front wheel), L / sin(max_steer) + track/2",
            ),
            "rear_axle_turn_radius": (
                self.rear_axle_turn_radius,
                "m",
                "rear-axle centre, L / tan(max_steer)",
            ),
            "top_speed_kmh": (
                self.top_speed * 3.6,
                "km/h",
                "level road: full drive force or power = rolling resistance + drag",
            ),
        }

    def replace(self, **changes: Any) -> VehicleParams:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """All fields as a plain dict."""
        return dataclasses.asdict(self)


def field_units() -> dict[str, str]:
    """Unit of every :class:`VehicleParams` field."""
    return {f.name: f.metadata.get("unit", "") for f in dataclasses.fields(VehicleParams)}


# ---------------------------------------------------------------------------- presets
VEHICLES: Registry[VehicleParams] = Registry("vehicle")


def _axle_stiffness(mass: float, lf: float, lr: float, cs: float) -> tuple[float, float]:
    """Per-axle cornering stiffness ``C_S · F_z`` [N/rad] from a normalised stiffness.

    ``cs`` is (front, rear) normalised cornering stiffness [1/rad], i.e. cornering
    stiffness per unit vertical load (CommonRoad's ``μ·C_S``).
    """
    length = lf + lr
    return cs[0] * mass * G * lr / length, cs[1] * mass * G * lf / length  # type: ignore[index]


def _max_steer(wheelbase: float, turn_radius: float, track: float) -> float:
    """Bicycle road-wheel angle from a kerb-to-kerb turning radius [rad].

    The quoted radius is that of the outer front wheel; the bicycle model's
    front wheel sits at the axle centre, on radius ``R − t/2``: sin δ = L / (R − t/2).
    """
    return math.asin(wheelbase / (turn_radius - 0.5 * track))


# Mahindra e2o (paper's car). Sources: manufacturer data for wheelbase 1958 mm,
# kerb mass 830 kg, width 1514 mm, 3.9 m turning radius, 19 kW motor; the rest is
# estimated and marked so.
_E2O_M = 830.0 + 75.0  # kerb mass + one 75 kg driver (EU convention)
_E2O_LF, _E2O_LR = 1.057, 0.901  # estimate: 54 % static load on the rear axle (rear motor)
_E2O_CF, _E2O_CR = _axle_stiffness(_E2O_M, _E2O_LF, _E2O_LR, (12.0, 18.0))  # estimate
E2O = VEHICLES.register("e2o")(
    VehicleParams(
        name="e2o",
        mass=_E2O_M,
        iz=round(_E2O_M * _E2O_LF * _E2O_LR, 1),  # estimate: dynamic index 1, Iz = m lf lr
        lf=_E2O_LF,
        lr=_E2O_LR,
        cf=round(_E2O_CF, 1),
        cr=round(_E2O_CR, 1),
        mu=0.9,  # dry asphalt, low-rolling-resistance city tyres (estimate)
        tire="fiala",
        max_steer=round(_max_steer(1.958, 3.9, 1.30), 4),  # track 1.30 m estimated
        max_steer_rate=0.5,  # robotised steering column (estimate)
        steer_tau=0.1,  # estimate
        steer_delay=0.04,  # estimate: CAN + motor driver latency
        steer_deadband=0.0,
        drag_coeff=round(0.5 * 1.2 * 0.34 * 2.0, 3),  # c_d 0.34, A 2.0 m² (estimates)
        c_rr=0.012,
        max_drive_force=1800.0,  # ~70 N m motor torque through the reduction gear (estimate)
        max_drive_power=19_000.0,  # manufacturer: 19 kW
        max_brake_force=round(0.8 * G * _E2O_M, 0),  # 0.8 g
        powertrain_tau=0.25,  # estimate
        track_width=1.30,
    )
)

# CommonRoad vehicle 2 (BMW 320i): m, Iz, lf, lr, mu, C_S from the CommonRoad
# vehicle-model parameters ("parameters_vehicle2"). Because C_Sf = C_Sr the
# linear single-track model of this car is neutral steer (K_us = 0).
_BMW_M, _BMW_LF, _BMW_LR, _BMW_MU = 1093.3, 1.156, 1.422884, 1.0489
_BMW_CF, _BMW_CR = _axle_stiffness(_BMW_M, _BMW_LF, _BMW_LR, (_BMW_MU * 20.89, _BMW_MU * 20.89))
BMW320I = VEHICLES.register("bmw320i")(
    VehicleParams(
        name="bmw320i",
        mass=_BMW_M,
        iz=1791.6,
        lf=_BMW_LF,
        lr=_BMW_LR,
        cf=round(_BMW_CF, 1),
        cr=round(_BMW_CR, 1),
        mu=_BMW_MU,
        tire="fiala",
        max_steer=round(_max_steer(_BMW_LF + _BMW_LR, 5.5, 1.50), 4),  # 11.0 m turning circle
        max_steer_rate=0.4,  # CommonRoad steering.v_max
        steer_tau=0.08,
        steer_delay=0.02,
        steer_deadband=0.0,
        drag_coeff=round(0.5 * 1.2 * 0.29 * 2.2, 3),  # c_d 0.29, A 2.2 m²
        c_rr=0.012,
        max_drive_force=4400.0,  # ~0.4 g at low speed
        max_drive_power=125_000.0,  # 320i (E90) rated power
        max_brake_force=round(0.9 * G * _BMW_M, 0),
        powertrain_tau=0.2,
        track_width=1.50,
    )
)
