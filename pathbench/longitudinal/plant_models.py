"""Throttle → speed plant models, their least-squares fits with confidence intervals, and the
choice of model structure by an information criterion.

Three structures, each with a dead time ``θ`` [s] and an offset that absorbs the resistances
at the operating point::

    integrator (IPDT):   v̇ = k u(t − θ) + c                 k [m/s² per unit throttle], c [m/s²]
    FOPDT:             τ v̇ = K u(t − θ) − v + b             K [m/s per unit], τ [s], b [m/s]
    second order:      two lags τ1, τ2 in series, gain K, delay θ, offset b

For a car whose resistance is ``F_r(v)`` and whose drive gives ``F_max`` at full throttle,
the FOPDT linearised at speed ``v0`` has ``τ = m / F_r'(v0)`` and ``K = F_max / F_r'(v0)``
(:func:`linearised`); with quadratic drag ``F_r' = 2 c_d v0``, so on the e2o at 20 km/h
``τ ≈ 200 s``. A record much shorter than ``τ`` shows only the initial slope ``K/τ``, and
then ``K`` and ``τ`` cannot be told apart: the intervals say so (:meth:`Fit.warnings`).

**Intervals.** The covariance of the estimate is the usual least-squares one,
``s² (JᵀJ)⁻¹`` with ``s² = RSS/(n − p)`` and ``J`` the Jacobian of the residuals at the
solution (``scipy.optimize.least_squares``), inflated by ``(1 + ρ)/(1 − ρ)``, ``ρ`` the
lag-1 autocorrelation of the residuals (the effective sample size of AR(1) errors): a model
whose structure is not quite right leaves correlated residuals, and the plain formula would
then claim a precision the record does not have. 95 % intervals are ``±1.96`` standard
errors. A parameter at a bound of the search box gets the interval of the unbounded
linearisation.

**Structure.** Each fit reports ``AIC = n ln(RSS/n) + 2p`` and ``BIC = n ln(RSS/n) + p ln n``;
:func:`choose` takes the lowest BIC (which penalises extra parameters more than AIC, so a
structure is only chosen when the record supports it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Protocol

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter

from pathbench.model.vehicle.params import VehicleParams

#: two-sided 95 % normal quantile
Z95 = 1.959963984540054


# --------------------------------------------------------------------------- simulation
def _delayed(t: np.ndarray, u: np.ndarray, theta: float) -> np.ndarray:
    """``u(t − θ)`` by linear interpolation (u before the start held at u[0])."""
    return np.interp(t - theta, t, u, left=u[0])


def _uniform(t: np.ndarray) -> float | None:
    """The step of ``t`` if it is uniform (to 1e-9 relative), else None."""
    dt = np.diff(t)
    return float(dt[0]) if len(dt) and np.ptp(dt) <= 1e-9 * abs(dt[0]) else None


def _lag(t: np.ndarray, x: np.ndarray, tau: float, y0: float) -> np.ndarray:
    """Response of ``τ ẏ = x − y`` to a piecewise-constant ``x`` sampled at ``t``
    (exact discretisation; a linear filter when the sampling is uniform)."""
    tau = max(tau, 1e-9)
    h = _uniform(t)
    if h is not None:
        a = math.exp(-h / tau)
        return lfilter([0.0, 1.0 - a], [1.0, -a], x, zi=[y0])[0]
    y = np.empty_like(x)
    y[0] = y0
    a = np.exp(-np.diff(t) / tau)
    for k in range(len(x) - 1):
        y[k + 1] = a[k] * y[k] + (1.0 - a[k]) * x[k]
    return y


def _integrate(t: np.ndarray, x: np.ndarray, y0: float) -> np.ndarray:
    """``ẏ = x`` for a piecewise-constant ``x`` sampled at ``t``."""
    return y0 + np.concatenate([[0.0], np.cumsum(x[:-1] * np.diff(t))])


class PlantModel(Protocol):
    """What a plant model offers: simulation of a record and one discrete step."""

    theta: float

    def simulate(self, t: np.ndarray, u: np.ndarray, v0: float) -> np.ndarray: ...

    def stepper(self, dt: float) -> tuple[Any, tuple[float, ...]]: ...


@dataclass(frozen=True)
class IPDT:
    """Integrator plus dead time: ``v̇ = k u(t − θ) + c``."""

    k: float  # [m/s² per unit throttle]
    theta: float  # [s]
    c: float  # [m/s²]

    def simulate(self, t: np.ndarray, u: np.ndarray, v0: float) -> np.ndarray:
        return _integrate(t, self.k * _delayed(t, u, self.theta) + self.c, v0)

    def stepper(self, dt: float) -> tuple[Any, tuple[float, ...]]:
        """``(f, s0)``: ``f(state, u) → state`` over ``dt`` (``state[-1]`` the speed) and
        the state at rest. The offset (the resistance at the operating point) acts only
        while moving; the speed stays ≥ 0."""

        def f(s: tuple[float, ...], u: float) -> tuple[float, ...]:
            v = s[0]
            return (max(v + dt * (self.k * u + (self.c if v > 0.1 else 0.0)), 0.0),)

        return f, (0.0,)


@dataclass(frozen=True)
class FOPDT:
    """First order plus dead time: ``τ v̇ = K u(t − θ) − v + b``."""

    K: float  # [m/s per unit throttle]
    tau: float  # [s]
    theta: float  # [s]
    b: float  # [m/s]

    def simulate(self, t: np.ndarray, u: np.ndarray, v0: float) -> np.ndarray:
        return _lag(t, self.K * _delayed(t, u, self.theta) + self.b, self.tau, v0)

    def stepper(self, dt: float) -> tuple[Any, tuple[float, ...]]:
        """As :meth:`IPDT.stepper`."""
        a = math.exp(-dt / self.tau)

        def f(s: tuple[float, ...], u: float) -> tuple[float, ...]:
            v = s[0]
            return (max(a * v + (1 - a) * (self.K * u + (self.b if v > 0.1 else 0.0)), 0.0),)

        return f, (0.0,)


@dataclass(frozen=True)
class SOPDT:
    """Two lags in series with gain ``K``, delay ``θ`` and offset ``b``."""

    K: float
    tau1: float
    tau2: float
    theta: float
    b: float

    def simulate(self, t: np.ndarray, u: np.ndarray, v0: float) -> np.ndarray:
        x = self.K * _delayed(t, u, self.theta) + self.b
        return _lag(t, _lag(t, x, self.tau1, v0), self.tau2, v0)

    def stepper(self, dt: float) -> tuple[Any, tuple[float, ...]]:
        """As :meth:`IPDT.stepper`; the state is (first lag, speed)."""
        a1, a2 = math.exp(-dt / self.tau1), math.exp(-dt / self.tau2)

        def f(s: tuple[float, ...], u: float) -> tuple[float, ...]:
            w, v = s
            w = a1 * w + (1 - a1) * (self.K * u + (self.b if v > 0.1 else 0.0))
            return (w, max(a2 * v + (1 - a2) * w, 0.0))

        return f, (0.0, 0.0)


#: structure name → (model class, parameter units) in the order of the dataclass fields
STRUCTURES: dict[str, tuple[type, dict[str, str]]] = {
    "integrator": (IPDT, {"k": "m/s²", "theta": "s", "c": "m/s²"}),
    "fopdt": (FOPDT, {"K": "m/s", "tau": "s", "theta": "s", "b": "m/s"}),
    "second_order": (SOPDT, {"K": "m/s", "tau1": "s", "tau2": "s", "theta": "s", "b": "m/s"}),
}


# --------------------------------------------------------------------------- statistics
def r_squared(y: np.ndarray, yhat: np.ndarray) -> float:
    """Coefficient of determination."""
    ss_tot = float(np.sum((y - np.mean(y)) ** 2))
    return 1.0 - float(np.sum((y - yhat) ** 2)) / ss_tot if ss_tot > 0 else math.nan


@dataclass
class Fit:
    """A fitted model with its statistics.

    Attributes
    ----------
    structure : str
        ``integrator``, ``fopdt`` or ``second_order``.
    model : IPDT, FOPDT or SOPDT
    stderr : dict
        Standard error of each parameter (NaN where the Jacobian is singular).
    cov : numpy.ndarray
        Covariance of the parameters, in the order of the model's fields.
    rss, r2, aic, bic : float
        Residual sum of squares [(m/s)²], R², AIC and BIC.
    n : int
        Number of samples; ``duration`` [s] the record's length.
    rho : float
        Lag-1 autocorrelation of the residuals (the covariance is inflated by
        ``(1 + ρ)/(1 − ρ)``).
    v0 : float
        The estimated speed at the start of the record [m/s].
    """

    structure: str
    model: Any
    stderr: dict[str, float]
    cov: np.ndarray
    rss: float
    r2: float
    aic: float
    bic: float
    n: int
    duration: float
    rho: float
    v0: float

    @property
    def values(self) -> dict[str, float]:
        """Parameter name → estimate."""
        return {f.name: float(getattr(self.model, f.name)) for f in fields(self.model)}

    def interval(self, name: str) -> tuple[float, float]:
        """95 % confidence interval of parameter ``name``."""
        v, s = self.values[name], self.stderr[name]
        return (v - Z95 * s, v + Z95 * s)

    def slope(self) -> tuple[float, float]:
        """The initial slope of the step response per unit throttle, ``K/τ`` (FOPDT),
        ``K/τ1`` (second order; at dead time θ + τ2) or ``k`` [m/s²], with its standard
        error (delta method)."""
        v = self.values
        if self.structure == "integrator":
            return v["k"], self.stderr["k"]
        tau = "tau" if self.structure == "fopdt" else "tau1"
        names = list(v)
        i, j = names.index("K"), names.index(tau)
        g = np.zeros(len(names))
        g[i], g[j] = 1.0 / v[tau], -v["K"] / v[tau] ** 2
        var = float(g @ self.cov @ g)
        return v["K"] / v[tau], math.sqrt(var) if var >= 0 else math.nan

    def unidentifiable(self) -> list[str]:
        """Parameters whose 95 % interval is wider than the value (offsets and dead times
        excepted: they may be 0), and a time constant (with its gain) more than ten times
        the record: over the record its response is a ramp bent by less than a tenth, and
        the linearised interval of such a fit is not to be trusted however narrow."""
        out = []
        v = self.values
        for name, val in v.items():
            if name in ("b", "c", "theta"):
                continue
            s = self.stderr[name]
            if not math.isfinite(s) or 2 * Z95 * s > abs(val):
                out.append(name)
        tau = "tau" if "tau" in v else ("tau1" if "tau1" in v else None)
        if tau and v[tau] > 10.0 * self.duration:
            out += [n for n in ("K", tau) if n not in out]
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary: each parameter with unit, standard error and interval."""
        units = STRUCTURES[self.structure][1]
        params = {}
        for name, val in self.values.items():
            lo, hi = self.interval(name)
            params[name] = {
                "value": val,
                "unit": units[name],
                "stderr": self.stderr[name],
                "ci95": [lo, hi],
            }
        k, ks = self.slope()
        return {
            "structure": self.structure,
            "params": params,
            "slope": [k, ks],
            "rss": self.rss,
            "r2": self.r2,
            "aic": self.aic,
            "bic": self.bic,
            "n": self.n,
            "rho": self.rho,
            "unidentifiable": self.unidentifiable(),
        }


def _fit(
    structure: str,
    t: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    starts: list[list[float]],
    lo: list[float],
    hi: list[float],
) -> Fit:
    """Least squares from each start, best kept. The initial speed is estimated with the
    model's parameters (a nuisance parameter): started from the first noisy sample, an
    integrating plant would carry that sample's error through the whole record."""
    cls, _ = STRUCTURES[structure]

    def res(p: np.ndarray) -> np.ndarray:
        return cls(*p[:-1]).simulate(t, u, p[-1]) - v

    y0 = float(np.mean(v[: min(len(v), 5)]))
    lo_, hi_ = np.array([*lo, -np.inf]), np.array([*hi, np.inf])
    best = None
    for x0 in starts:
        x0 = np.clip([*x0, y0], lo_ + 1e-12, hi_ - 1e-12)
        r = least_squares(res, x0, bounds=(lo_, hi_), x_scale="jac")
        if best is None or r.cost < best.cost:
            best = r
    assert best is not None
    model = cls(*best.x[:-1])
    e = best.fun
    n, p = len(e), len(best.x)
    rss = float(e @ e)
    rho = float(np.clip(np.corrcoef(e[:-1], e[1:])[0, 1], 0.0, 0.999)) if rss > 0 else 0.0
    jac = best.jac
    cov = np.linalg.pinv(jac.T @ jac) * rss / max(n - p, 1) * (1 + rho) / (1 - rho)
    if np.linalg.matrix_rank(jac) < p:
        cov = np.full((p, p), math.nan)
    cov = cov[:-1, :-1]
    names = [f.name for f in fields(cls)]
    se = {nm: math.sqrt(cov[i, i]) if cov[i, i] >= 0 else math.nan for i, nm in enumerate(names)}
    ll = n * math.log(max(rss, 1e-300) / n)
    return Fit(
        structure,
        model,
        se,
        cov,
        rss,
        r_squared(v, v + e),
        ll + 2 * p,
        ll + p * math.log(n),
        n,
        float(t[-1] - t[0]),
        rho,
        float(best.x[-1]),
    )


def fit_integrator(t: np.ndarray, u: np.ndarray, v: np.ndarray) -> Fit:
    """Least-squares integrator-plus-dead-time fit."""
    a = np.vstack([u - np.mean(u), np.ones_like(u)]).T
    k0, c0 = np.linalg.lstsq(a, np.gradient(v, t), rcond=None)[0]
    c0 = c0 - k0 * float(np.mean(u))
    return _fit(
        "integrator", t, u, v, [[k0, 0.2, c0]], [-np.inf, 0.0, -np.inf], [np.inf, 5.0, np.inf]
    )


def fit_fopdt(t: np.ndarray, u: np.ndarray, v: np.ndarray) -> Fit:
    """Least-squares FOPDT fit (started from three time constants, 2, 20 and 200 s)."""
    slope = np.polyfit(t, v, 1)[0]
    du = float(np.std(u)) or 1.0
    starts = [[max(abs(slope) * tau0 / du, 0.1), tau0, 0.2, 0.0] for tau0 in (2.0, 20.0, 200.0)]
    return _fit("fopdt", t, u, v, starts, [1e-6, 0.05, 0.0, -np.inf], [np.inf, 1e4, 5.0, np.inf])


def fit_second_order(t: np.ndarray, u: np.ndarray, v: np.ndarray, first: Fit) -> Fit:
    """Least-squares second-order fit started from the FOPDT one."""
    fo = first.model
    x0 = [fo.K, fo.tau, max(0.1 * fo.tau, 0.05), fo.theta, fo.b]
    x1 = [fo.K, fo.tau, max(fo.theta, 0.05), 0.0, fo.b]
    return _fit(
        "second_order",
        t,
        u,
        v,
        [x0, x1],
        [1e-6, 0.05, 0.01, 0.0, -np.inf],
        [np.inf, 1e4, 1e3, 5.0, np.inf],
    )


def fit_all(t: np.ndarray, u: np.ndarray, v: np.ndarray) -> dict[str, Fit]:
    """The three structures fitted to one record."""
    fo = fit_fopdt(t, u, v)
    return {
        "integrator": fit_integrator(t, u, v),
        "fopdt": fo,
        "second_order": fit_second_order(t, u, v, fo),
    }


def choose(fits: dict[str, Fit]) -> str:
    """The structure with the lowest BIC."""
    return min(fits, key=lambda s: fits[s].bic)


def linearised(vehicle: VehicleParams, v0: float) -> dict[str, float]:
    """The physical FOPDT of ``vehicle`` at speed ``v0`` [m/s] (straight, flat road, drive
    not power-limited): ``τ = m / (2 c_d v0)`` [s], ``K = F_max / (2 c_d v0)`` [m/s],
    ``K/τ = F_max / m`` [m/s²]; the powertrain lag is the second lag."""
    dfdv = 2.0 * vehicle.drag_coeff * v0
    return {
        "tau": vehicle.mass / dfdv,
        "K": vehicle.max_drive_force / dfdv,
        "slope": vehicle.max_drive_force / vehicle.mass,
        "tau2": vehicle.powertrain_tau,
    }
