"""Adaptive PID speed controller: the paper's modified MIT rule.

After Alonso-Quesada et al. (2013), as printed in the paper, per control sample::

    e     = v_ref − v
    e_m  ← e_m + Δt/(τ_m + Δt) (e − e_m)          (first-order low-pass of e: the "model")
    D     = (e − e_prev)/Δt,   D_m = (e_m − e_m,prev)/Δt
    K_p  ← K_p + γ_p |e − e_m|
    K_i  ← K_i + γ_i e_m
    K_d  ← K_d + γ_d |D − D_m|
    u     = K_p e + K_i Σ e Δt + K_d D,   u ∈ [−1, 1]

Additions the paper leaves out, each needed for a controller that runs for long:

* **gain bounds**: every gain is clipped to ``[0, gain_max × its initial value]``
  (and ``K_i`` cannot go negative), so a long transient cannot make it explode;
  ``gain_max: null`` removes the upper bound (with ``leak: 0``: the paper's rule, gains
  kept non-negative, as a negative gain would turn the loop's sign). The bound is a
  confound for a comparison: with the defaults ``K_p`` reaches ``3 × 0.5`` within a
  fraction of a second of a step and stays there through the transient, so the bounded
  controller answers like a fixed PID at the bounded gains (tested);
* **leak**: each step every gain relaxes toward its initial value,
  ``K ← K − leak Δt (K − K0)`` (σ-modification), so gains cannot drift without
  limit on a long run; ``leak = 0`` gives the paper's rule exactly;
* **anti-windup**: conditional integration, as in the fixed PID;
* ``reset(u0)`` for a bumpless rolling start (output ``u0`` at zero error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pathbench.control.observation import Observation
from pathbench.control.speed.base import SPEED_CONTROLLERS, SpeedController
from pathbench.control.speed.pid import pid_output
from pathbench.core.config import require


@SPEED_CONTROLLERS.register("adaptive_pid")
class AdaptivePID(SpeedController):
    """PID whose gains adapt by the modified MIT rule (with bounds and leak)."""

    @dataclass(frozen=True)
    class Params:
        kp: float = field(
            default=0.5, metadata={"doc": "initial proportional gain", "unit": "1/(m/s)"}
        )
        ki: float = field(default=0.1, metadata={"doc": "initial integral gain", "unit": "1/m"})
        kd: float = field(
            default=0.0, metadata={"doc": "initial derivative gain", "unit": "s/(m/s)"}
        )
        gamma_p: float = field(
            default=0.1, metadata={"doc": "learning rate of Kp (per sample)", "unit": "-"}
        )
        gamma_i: float = field(
            default=0.1, metadata={"doc": "learning rate of Ki (per sample)", "unit": "-"}
        )
        gamma_d: float = field(
            default=0.0, metadata={"doc": "learning rate of Kd (per sample)", "unit": "-"}
        )
        tau_m: float = field(
            default=1.0, metadata={"doc": "reference-model time constant", "unit": "s"}
        )
        gain_max: float | None = field(
            default=3.0,
            metadata={"doc": "gain bound, x initial gain; null = no upper bound", "unit": "-"},
        )
        leak: float = field(
            default=0.05, metadata={"doc": "relaxation rate to the initial gains", "unit": "1/s"}
        )

        def __post_init__(self) -> None:
            gains = ("kp", "ki", "kd", "gamma_p", "gamma_i", "gamma_d", "leak")
            require(self, positive=("tau_m",), non_negative=gains)
            if self.gain_max is not None and not self.gain_max > 0:
                from pathbench.core.config import ParamError

                raise ParamError("gain_max", f"must be > 0 or null, got {self.gain_max}")

    def reset(self, u0: float = 0.0) -> None:
        p = self.params
        self.kp, self.ki, self.kd = p.kp, p.ki, p.kd
        self._u0 = u0
        self._integral = 0.0
        self._e_prev: float | None = None
        self._em = 0.0
        self._em_prev = 0.0
        self.history: list[tuple[float, float, float]] = []
        self._dt = 0.0  # the control period, known from the first command

    def adapt(self, e: float, dt: float) -> tuple[float, float]:
        """One step of the modified MIT rule; returns ``(D, D_m)``."""
        p = self.params
        if self._e_prev is None:
            self._e_prev = e
            self._em = e
            self._em_prev = e
        em = self._em + dt / (p.tau_m + dt) * (e - self._em)
        d = (e - self._e_prev) / dt
        dm = (em - self._em_prev) / dt
        kp = self.kp + p.gamma_p * abs(e - em)
        ki = self.ki + p.gamma_i * em
        kd = self.kd + p.gamma_d * abs(d - dm)
        if p.leak:
            kp -= p.leak * dt * (kp - p.kp)
            ki -= p.leak * dt * (ki - p.ki)
            kd -= p.leak * dt * (kd - p.kd)
        g = p.gain_max
        if g is None:  # unbounded above (the paper's rule)
            self.kp, self.ki, self.kd = max(kp, 0.0), max(ki, 0.0), max(kd, 0.0)
        else:
            self.kp = min(max(kp, 0.0), g * p.kp) if p.kp > 0 else max(kp, 0.0)
            self.ki = min(max(ki, 0.0), g * p.ki) if p.ki > 0 else max(ki, 0.0)
            self.kd = min(max(kd, 0.0), g * p.kd) if p.kd > 0 else max(kd, 0.0)
        self._e_prev, self._em_prev, self._em = e, em, em
        return d, dm

    def command(self, v_ref: float, obs: Observation, dt: float) -> float:
        e = v_ref - obs.vx
        d, _ = self.adapt(e, dt)
        self.history.append((self.kp, self.ki, self.kd))
        self._dt = dt
        u, self._integral = pid_output(
            self._u0, self.kp, self.ki, e, self._integral, dt, self.kd * d
        )
        return u

    def stats(self) -> dict[str, float]:
        """Final gains, and ``time_at_bound`` [s]: control time with any gain at its upper
        bound (NaN without a bound)."""
        return {
            "kp_final": self.kp,
            "ki_final": self.ki,
            "kd_final": self.kd,
            "time_at_bound": self.time_at_bound(),
        }

    def time_at_bound(self) -> float:
        """Seconds of the run with any gain at its upper bound (NaN: no bound)."""
        p = self.params
        if p.gain_max is None:
            return math.nan
        init = (p.kp, p.ki, p.kd)
        tops = [p.gain_max * g for g in init]

        def at_bound(h: tuple[float, float, float]) -> bool:
            return any(
                g0 > 0 and k >= top * (1 - 1e-12) for k, top, g0 in zip(h, tops, init, strict=True)
            )

        n = sum(1 for h in self.history if at_bound(h))
        return n * self._dt

    def trace_columns(self) -> dict[str, list[float]]:
        """The gains at every control sample: ``speed_kp``, ``speed_ki``, ``speed_kd``."""
        return {
            name: [h[i] for h in self.history]
            for i, name in enumerate(("speed_kp", "speed_ki", "speed_kd"))
        }
