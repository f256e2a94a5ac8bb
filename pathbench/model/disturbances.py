"""Road disturbances: bank, side wind with gusts, and a bumpy surface.

All act on the simulated car only, as external forces at the CG (see
:meth:`pathbench.model.vehicle.models.BicycleModel.set_external`):

* **bank** ``φ``: the lateral component of gravity, ``F_y = −m g sin φ`` (a
  positive bank lowers the right-hand side of the road, pushing the car right);
* **side wind**: a mean lateral force plus gusts, a first-order Gauss–Markov
  process in time (standard deviation ``gust_std_n``, correlation time ``gust_tau_s``);
* **bumps**: a longitudinal force, a first-order Gauss–Markov process in
  *distance* (standard deviation ``bump_force_std_n``, correlation length
  ``bump_length_m``), so a faster car meets the bumps at a higher frequency —
  the paper's low-frequency speed oscillation on a bumpy test track.

The random parts are drawn from a generator seeded by the job, independent of
the sensor noise.
"""

from __future__ import annotations

import dataclasses
import math
import random
from dataclasses import dataclass, field

from pathbench.core.config import require
from pathbench.model.vehicle.params import G


@dataclass(frozen=True)
class RoadSpec:
    """Road disturbances (SI units; ``bank`` in rad — campaigns take ``bank_deg``)."""

    bank: float = field(
        default=0.0, metadata={"doc": "road bank angle, + = right side low", "unit": "rad"}
    )
    wind_force_n: float = field(
        default=0.0, metadata={"doc": "mean lateral wind force, + = to the left", "unit": "N"}
    )
    gust_std_n: float = field(
        default=0.0, metadata={"doc": "gust force standard deviation", "unit": "N"}
    )
    gust_tau_s: float = field(default=2.0, metadata={"doc": "gust correlation time", "unit": "s"})
    bump_force_std_n: float = field(
        default=0.0, metadata={"doc": "bump longitudinal force standard deviation", "unit": "N"}
    )
    bump_length_m: float = field(
        default=5.0, metadata={"doc": "bump correlation length", "unit": "m"}
    )
    grade_pct: float = field(
        default=0.0,
        metadata={"doc": "road grade along the direction of travel, + = uphill", "unit": "%"},
    )

    def __post_init__(self) -> None:
        require(
            self,
            positive=("gust_tau_s", "bump_length_m"),
            non_negative=("gust_std_n", "bump_force_std_n"),
        )
        from pathbench.core.config import ParamError

        if not abs(self.bank) < 0.5:
            raise ParamError("bank", f"must be within ±0.5 rad (±28.6°), got {self.bank}")
        if not abs(self.grade_pct) <= 30.0:
            raise ParamError("grade_pct", f"must be within ±30 %, got {self.grade_pct}")

    @property
    def active(self) -> bool:
        """True if any disturbance is present."""
        return any(
            (self.bank, self.wind_force_n, self.gust_std_n, self.bump_force_std_n, self.grade_pct)
        )

    def to_spec(self) -> dict[str, float]:
        """The fields for a job spec: ``grade_pct`` only when set, so that the ids of jobs
        from before it existed do not change."""
        out = dataclasses.asdict(self)
        if not out["grade_pct"]:
            del out["grade_pct"]
        return out


class RoadDisturbance:
    """Generates the external forces of a :class:`RoadSpec` along one run.

    Parameters
    ----------
    spec
        The disturbances.
    mass
        Mass of the simulated car [kg] (for the bank and grade forces).
    seed
        Seed of the gust and bump generator.
    c_rr
        Rolling-resistance coefficient of the simulated car (on a grade the normal load,
        and with it the rolling resistance, falls by ``cos θ``).

    On a grade θ = atan(grade_pct / 100) the road adds the longitudinal force
    ``−m g sin θ + c_rr m g (1 − cos θ)``: gravity along the road, and the rolling resistance
    ``c_rr m g`` that the vehicle model charges on the level corrected to ``c_rr m g cos θ``.
    """

    def __init__(self, spec: RoadSpec, mass: float, seed: int, c_rr: float = 0.0) -> None:
        self.spec = spec
        self.gauss = random.Random(seed).gauss
        self.f_bank = -mass * G * math.sin(spec.bank)
        th = math.atan(spec.grade_pct / 100.0)
        self.f_grade = -mass * G * math.sin(th) + c_rr * mass * G * (1.0 - math.cos(th))
        g = self.gauss
        self.gust = g(0.0, spec.gust_std_n) if spec.gust_std_n else 0.0
        self.bump = g(0.0, spec.bump_force_std_n) if spec.bump_force_std_n else 0.0
        self._dt, self._ga, self._gb = -1.0, 0.0, 0.0

    def forces(self, dt: float, ds: float) -> tuple[float, float]:
        """(longitudinal, lateral) force [N] after ``dt`` seconds and ``ds`` metres."""
        sp = self.spec
        g = self.gauss
        if sp.gust_std_n:
            if dt != self._dt:  # the step is constant in a run: compute its factors once
                a = math.exp(-dt / sp.gust_tau_s)
                self._dt, self._ga, self._gb = dt, a, math.sqrt(1.0 - a * a) * sp.gust_std_n
            self.gust = self._ga * self.gust + g(0.0, self._gb)
        if sp.bump_force_std_n and ds > 0.0:
            a = math.exp(-ds / sp.bump_length_m)
            self.bump = a * self.bump + math.sqrt(1.0 - a * a) * g(0.0, sp.bump_force_std_n)
        return self.bump + self.f_grade, self.f_bank + sp.wind_force_n + self.gust
