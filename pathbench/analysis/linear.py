r"""Linear closed-loop analysis of a lateral tracker on the vehicle: poles, margins and the
steady-state error on an arc, from the tracker's own ``steer()``.

**Plant** (SI units). The lateral-error model about a path of curvature ``κ`` at forward
speed ``v``, with the path's yaw rate ``ψ̇_des = v κ`` as a known input:

* ``dynamic`` — Rajamani's linear-tyre error model (*Vehicle Dynamics and Control*, eq. 2.45),
  the LQR's model: ``x = [e1, ė1, e2, ė2]`` (CG cross-track error, positive left; heading
  error), ``ẋ = A x + B δ + E ψ̇_des`` with ``E = [0, (cr lr − cf lf)/(m v) − v, 0,
  −(cf lf² + cr lr²)/(Iz v)]``;
* ``kinematic`` — the kinematic bicycle about the CG, linearised: ``ė1 = v e2 + v (lr/L) δ``,
  ``ė2 = (v/L) δ − ψ̇_des``.

The steering actuator is the simulator's: a first-order lag ``steer_tau`` (a state ``δ``) and a
transport delay ``steer_delay`` (+ ``extra_steer_delay``); its **rate limit is not modelled**
(a linear model cannot), nor the steering-angle limit, nor the tyres' saturation. The
command is held over the control period ``T`` (zero-order hold) and the delay ``d = n T + ε``
is exact: the input over a period is ``u[k−n−1]`` for ``ε`` and ``u[k−n]`` for ``T − ε``, both
terms from matrix exponentials (no Padé approximant). ``ideal=True`` drops the actuator (the
wheel angle is the command, no delay) for comparisons with continuous-time closed forms.

**Tracker.** Every tracker is linearised the same way, numerically through its own
``steer()``, so the analysis cannot drift from the code and plugin trackers are analysed
too: the tracker is driven along the path at the equilibrium (zero error) until its output
settles (``u0``, the feed-forward on an arc), then with small random errors, and a linear
model with memory (ARX: ``u[k] − u0 = Σ_{j≤m} D_j y[k−j] + Σ_{1≤j≤na} a_j (u[k−j] − u0)``, ``y``
the plant state and the measured wheel angle) is fitted by least squares. It is exact for a
linear law with that memory — pure pursuit, Stanley and LQR are static (``m = 0``), the PID's
integral and derivative need ``m = 2, na = 1``, MPC's previous move ``na = 1`` — and the fit's
relative residual is reported (``fit_residual``); MPC's constraints are not represented (the
map is that of its first move near the equilibrium, where no constraint is active).

**Outputs**: the closed-loop poles (discrete; spectral radius ``rho`` < 1 is stable), the
dominant pair's equivalent continuous damping and natural frequency (``s = ln z / T``), gain,
phase and delay margins of the loop broken at the steering command (from its exact
discrete frequency response; the delay margin is the phase margin over the crossover),
and the linear steady-state cross-track error on the arc.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import expm

from pathbench.analysis.margins import frequency_response, margins, open_loop, response_of  # noqa: F401 (re-exported)
from pathbench.control.observation import Observation
from pathbench.core.errors import ConfigError
from pathbench.model.path import Path
from pathbench.model.vehicle.params import VehicleParams

#: random excitation of each plant state (e1 [m], ė1 [m/s], e2 [rad], ė2 [rad/s], δ [rad])
EXCITE = {"e1": 3e-4, "de1": 3e-4, "e2": 3e-5, "de2": 3e-5, "delta": 3e-5}
#: ARX orders tried, least memory first: (measurement lags, own-output lags)
ORDER_LADDER = ((0, 0), (0, 1), (1, 1), (2, 1), (2, 2), (3, 3))
#: relative residual under which a fit is taken as the law itself
FIT_EXACT = 1e-4
WARMUP, SAMPLES = 4, 36
#: most control steps the warm-up may take to settle
WARMUP_MAX = 2000


# --------------------------------------------------------------------------- plant
@dataclass(frozen=True)
class Plant:
    """A continuous linear plant ``ẋ = A x + B u_d + E ψ̇_des`` and its state names."""

    A: np.ndarray
    B: np.ndarray
    E: np.ndarray
    names: tuple[str, ...]
    delay: float  # [s] transport delay of the command
    lag: bool  # whether δ is a state (first-order actuator lag)


def plant(
    vehicle: VehicleParams,
    v: float,
    model: str = "dynamic",
    *,
    ideal: bool = False,
    extra_delay: float = 0.0,
) -> Plant:
    """The error model at speed ``v`` [m/s] with the steering actuator (unless ``ideal``)."""
    if not v > 0:
        raise ConfigError(f"speed must be > 0, got {v * 3.6:g} km/h", key="--speed-kmh")
    if model == "dynamic":
        from pathbench.control.trackers.lqr import error_model, path_rate_input

        a, b = error_model(vehicle, v)
        e = path_rate_input(vehicle, v).reshape(4, 1)
        names: tuple[str, ...] = ("e1", "de1", "e2", "de2")
    elif model == "kinematic":
        L = vehicle.wheelbase
        a = np.array([[0.0, v], [0.0, 0.0]])
        b = np.array([[v * vehicle.lr / L], [v / L]])
        e = np.array([[0.0], [-1.0]])
        names = ("e1", "e2")
    else:
        raise ConfigError(f"unknown model '{model}'", key="--model", hint="dynamic or kinematic")
    if ideal:
        return Plant(a, b, e, names, 0.0, False)
    tau = vehicle.steer_tau
    delay = vehicle.steer_delay + extra_delay
    if tau <= 0:
        return Plant(a, b, e, names, delay, False)
    n = len(names)
    aa = np.zeros((n + 1, n + 1))
    aa[:n, :n], aa[:n, n:] = a, b
    aa[n, n] = -1.0 / tau
    bb = np.zeros((n + 1, 1))
    bb[n, 0] = 1.0 / tau
    ee = np.vstack([e, [[0.0]]])
    return Plant(aa, bb, ee, (*names, "delta"), delay, True)


def _zoh(a: np.ndarray, b: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """``(e^{A t}, ∫_0^t e^{A σ} dσ B)``."""
    n, k = a.shape[0], b.shape[1]
    big = np.zeros((n + k, n + k))
    big[:n, :n], big[:n, n:] = a, b
    ex = expm(big * t)
    return ex[:n, :n], ex[:n, n:]


@dataclass(frozen=True)
class Discrete:
    """``x[k+1] = Φ x[k] + Γ0 u[k−n] + Γ1 u[k−n−1] + Ed ψ̇_des`` at period ``T``."""

    Phi: np.ndarray
    G0: np.ndarray
    G1: np.ndarray
    Ed: np.ndarray
    n: int
    T: float


def discretise(p: Plant, T: float) -> Discrete:
    """Exact zero-order-hold discretisation with the (fractional) transport delay."""
    n = int(math.floor(p.delay / T + 1e-9))
    eps = p.delay - n * T
    if eps < 1e-12:
        eps = 0.0
    phi, gam = _zoh(p.A, p.B, T)
    phi_a, g0 = _zoh(p.A, p.B, T - eps)
    _, g_eps = _zoh(p.A, p.B, eps) if eps > 0 else (None, np.zeros_like(p.B))
    g1 = phi_a @ g_eps
    _, ed = _zoh(p.A, p.E, T)
    assert np.allclose(g0 + g1, gam, atol=1e-12 * (1 + np.abs(gam).max()))
    return Discrete(phi, g0, g1, ed, n, T)


# --------------------------------------------------------------------------- tracker
def _observe(
    obs: Observation,
    x: np.ndarray,
    names: tuple[str, ...],
    path: Path,
    s: float,
    v: float,
    delta: float,
    vehicle: VehicleParams,
) -> None:
    """Fill ``obs`` with the vehicle state whose errors are ``x`` at arc length ``s``."""
    st = dict(zip(names, x, strict=True))
    e1, e2 = st["e1"], st["e2"]
    px, py, th, kappa = path.evaluate(s)
    obs.x, obs.y = px - e1 * math.sin(th), py + e1 * math.cos(th)
    obs.yaw = th + e2
    obs.vx = v
    obs.steer = delta
    if "de1" in st:  # dynamic model: ė1 = vy + v e2, ė2 = r − v κ
        obs.vy = st["de1"] - v * e2
        obs.yaw_rate = st["de2"] + v * kappa
    else:  # kinematic: sideslip and yaw rate follow from the wheel angle
        L = vehicle.wheelbase
        obs.vy = v * vehicle.lr / L * delta
        obs.yaw_rate = v / L * delta


@dataclass
class Law:
    """The tracker's identified linear law ``u[k] = u0 + Σ D_j y[k−j] + Σ a_j (u[k−j] − u0)``.

    ``y`` is the plant state followed by the measured wheel angle. ``residual`` is the fit's
    relative RMS residual.
    """

    u0: float
    D: list[np.ndarray]
    a: list[float]
    residual: float


@functools.lru_cache(maxsize=64)
def _line_or_arc(kappa: float, length: float) -> Path:
    return Path.from_segments([("arc", length, kappa)] if kappa else [("line", length)])


def _path(kappa: float, length: float) -> Path:
    """A straight or an arc at least ``length`` [m] long (cached by 1 km steps)."""
    return _line_or_arc(kappa, 1000.0 * math.ceil(length / 1000.0))


def identify_law(
    tracker: Any,
    vehicle: VehicleParams,
    names: tuple[str, ...],
    v: float,
    kappa: float,
    T: float,
    lag: bool,
    seed: int = 0,
) -> Law:
    """Fit the tracker's law near the equilibrium on a path of curvature ``kappa``: first
    zero errors with the wheel at the last command until the output settles (``u0``), then
    small random errors (and, with an actuator lag, a random wheel angle about ``u0``)."""
    path = _path(kappa, v * T * (WARMUP_MAX + SAMPLES) + 100.0)
    tracker.reset()
    obs = Observation()
    p = len(names)
    rng = np.random.default_rng(seed)
    scale = np.array([EXCITE[n] for n in names])
    i_d = names.index("delta") if lag else None
    ys, us = [], []
    u_prev = 0.0
    k = 0

    def step(x: np.ndarray, delta: float) -> float:
        nonlocal k
        obs.t = k * T
        _observe(obs, x, names, path, 5.0 + v * T * k, v, delta, vehicle)
        k += 1
        u = float(tracker.steer(obs, path))
        if not math.isfinite(u):
            raise ConfigError(
                f"{tracker.registry_name}: steer() is not finite near the "
                f"equilibrium at {v * 3.6:g} km/h",
                key="tracker",
            )
        return u

    # warm-up at the equilibrium (the wheel at the last command) until the output settles
    settled = 0
    while settled < 3:
        if k >= WARMUP_MAX:
            raise ConfigError(
                f"{tracker.registry_name}: the steering does not settle at the "
                f"equilibrium within {WARMUP_MAX} steps, so it has no "
                "linearisation there",
                key="tracker",
            )
        x = np.zeros(p)
        if i_d is not None:
            x[i_d] = u_prev
        u = step(x, u_prev)
        settled = settled + 1 if abs(u - u_prev) <= 1e-9 * max(1.0, abs(u)) else 0
        u_prev = u
    u0 = u_prev
    for _ in range(WARMUP):  # the regression's first rows: the settled equilibrium
        ys.append(np.zeros(len(names) + (0 if i_d is not None else 1)))
        us.append(u0)
    for _ in range(SAMPLES):
        x = rng.normal(0.0, 1.0, p) * scale
        if i_d is not None:
            x[i_d] += u0
        delta = x[i_d] if i_d is not None else u_prev
        u = step(x, delta)
        y = x.copy()
        if i_d is not None:
            y[i_d] -= u0
        ys.append(y if i_d is not None else np.r_[y, delta - u0])
        us.append(u)
        u_prev = u
    Y, U = np.array(ys), np.array(us) - u0
    best = None
    for m, na in ORDER_LADDER:  # the least memory that reproduces the law
        law = _fit(Y, U, m, na, u0)
        if best is None or law.residual < 0.5 * best.residual:
            best = law
        if law.residual < FIT_EXACT:
            return law
    assert best is not None
    return best


def _fit(Y: np.ndarray, U: np.ndarray, m: int, na: int, u0: float) -> Law:
    """Least-squares ARX law of orders ``(m, na)`` on the excitation samples."""
    ny = Y.shape[1]
    ks = np.arange(WARMUP + max(m, na), WARMUP + SAMPLES)
    blocks = [Y[ks - j] for j in range(m + 1)] + [U[ks - j][:, None] for j in range(1, na + 1)]
    phi, b = np.hstack(blocks), U[ks]
    cols = np.abs(phi).max(axis=0)
    cols[cols == 0] = 1.0
    sol = np.linalg.lstsq(phi / cols, b, rcond=1e-10)[0] / cols
    res = b - phi @ sol
    resid = float(np.sqrt(np.mean(res**2)) / max(np.sqrt(np.mean(b**2)), 1e-300))
    D = [sol[j * ny : (j + 1) * ny] for j in range(m + 1)]
    return Law(u0, D, [float(x) for x in sol[(m + 1) * ny :]], resid)


# --------------------------------------------------------------------------- closed loop
@dataclass
class Loop:
    """The closed loop at one operating point, in deviations from the reference point
    (zero errors, wheel and past commands at ``u0``): ``X[k+1] = A X[k] + c``.

    ``X`` is the plant state with its past commands ``u[k−1..k−M]``, then the law's memory.
    The loop broken at the steering command is ``L(z) = −C(z) P(z)``: ``P = (Ap, Bp, Cp)``
    from the command to the measurement (with the delay), ``C = (Ac, Bc, Cc, Dc)`` the law;
    ``e1`` is the index of the cross-track error.
    """

    A: np.ndarray
    c: np.ndarray
    T: float
    P: tuple[np.ndarray, np.ndarray, np.ndarray]
    C: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    law: Law
    e1: int = 0


def close_loop(d: Discrete, law: Law, names: tuple[str, ...], lag: bool, w: float) -> Loop:
    """Assemble the closed loop of plant ``d`` and law ``law`` (``w = v κ`` [rad/s])."""
    p = len(names)
    ny = p + (0 if lag else 1)
    m, na = len(law.D) - 1, len(law.a)
    M = d.n + 2
    nz = p + M
    Ap, Bp, Ep = np.zeros((nz, nz)), np.zeros((nz, 1)), np.zeros((nz, 1))
    Ap[:p, :p] = d.Phi
    Ep[:p] = d.Ed
    for lag_k, g in ((d.n, d.G0), (d.n + 1, d.G1)):
        if lag_k == 0:
            Bp[:p] += g
        else:
            Ap[:p, p + lag_k - 1] += g[:, 0]
    Bp[p, 0] = 1.0  # u[k-1] at k+1 is u[k]
    for j in range(1, M):
        Ap[p + j, p + j - 1] = 1.0
    Cp = np.zeros((ny, nz))
    Cp[:p, :p] = np.eye(p)
    if not lag:
        Cp[p, p] = 1.0  # the measured wheel angle is the last command
    # keep only the measurements the law uses (a smaller loop; the same transfer)
    big = max((float(np.max(np.abs(d_))) for d_ in law.D), default=0.0)
    used = [c for c in range(ny) if any(abs(d_[c]) > 1e-12 * big for d_ in law.D)] or [0]
    Cp = Cp[used]
    law = Law(law.u0, [d_[used] for d_ in law.D], law.a, law.residual)
    ny = len(used)
    # the reference point and the constant drift of the plant there
    z_ref = np.zeros(nz)
    z_ref[p:] = law.u0
    if lag:
        z_ref[names.index("delta")] = law.u0
    c = Ap @ z_ref + Bp[:, 0] * law.u0 + Ep[:, 0] * w - z_ref
    # the law: states [y[k-1..k-m], du[k-1..k-na]]
    nc = m * ny + na
    Ac, Bc, Cc = np.zeros((nc, nc)), np.zeros((nc, ny)), np.zeros((1, nc))
    Dc = law.D[0].reshape(1, ny)
    for j in range(1, m + 1):
        Cc[0, (j - 1) * ny : j * ny] = law.D[j]
        if j > 1:
            Ac[(j - 1) * ny : j * ny, (j - 2) * ny : (j - 1) * ny] = np.eye(ny)
    if m:
        Bc[:ny, :] = np.eye(ny)
    for j in range(1, na + 1):
        Cc[0, m * ny + j - 1] = law.a[j - 1]
    if na:
        Ac[m * ny, :] += Cc[0]
        Bc[m * ny, :] += Dc[0]
        for j in range(1, na):
            Ac[m * ny + j, m * ny + j - 1] = 1.0
    A = np.block([[Ap + Bp @ Dc @ Cp, Bp @ Cc], [Bc @ Cp, Ac]]) if nc else Ap + Bp @ Dc @ Cp
    cc = np.r_[c, np.zeros(nc)]
    return Loop(A, cc, d.T, (Ap, Bp, Cp), (Ac, Bc, Cc, Dc), law, names.index("e1"))


# --------------------------------------------------------------------------- figures
def dominant(poles: np.ndarray, T: float) -> tuple[float, float, complex]:
    """Damping ratio and natural frequency [rad/s] of the slowest-decaying pole's equivalent
    continuous pole ``s = ln z / T``, and that ``s``. Poles at the origin (pure delays)
    are left out."""
    z = poles[np.abs(poles) > 1e-9]
    if not len(z):
        return math.nan, math.nan, complex(math.nan)
    s = np.log(z.astype(complex)) / T
    k = int(np.argmax(s.real))
    wn = abs(s[k])
    return (-s[k].real / wn if wn > 0 else math.nan), float(wn), complex(s[k])


def analyze_point(
    tracker: str,
    params: dict[str, Any] | None,
    vehicle: VehicleParams,
    v: float,
    *,
    kappa: float = 0.0,
    model: str = "dynamic",
    control_period: float = 0.02,
    ideal: bool = False,
    extra_delay: float = 0.0,
    plant_vehicle: VehicleParams | None = None,
) -> dict[str, Any]:
    """Everything the analysis says about one operating point (SI units). The tracker is
    designed on ``vehicle``; the plant is ``plant_vehicle`` (default the same car: a
    campaign's ``plant:`` perturbation gives the model-mismatch case).

    Returns ``rho`` (spectral radius), ``stable``, ``zeta``, ``wn`` [rad/s] and ``s_dom`` of the
    dominant pole, the margins (:func:`margins`), ``ss_cte`` [m] (steady-state ``e1`` of the
    linear loop on the arc; NaN if unstable), ``fit_residual``, ``poles`` and the ``loop``.
    """
    from pathbench.control.trackers import TRACKERS

    car = plant_vehicle or vehicle
    trk = TRACKERS.get(tracker)(params or {}, vehicle, control_period)
    pl = plant(car, v, model, ideal=ideal, extra_delay=extra_delay)
    law = identify_law(trk, car, pl.names, v, kappa, control_period, pl.lag)
    d = discretise(pl, control_period)
    loop = close_loop(d, law, pl.names, pl.lag, v * kappa)
    poles = np.linalg.eigvals(loop.A)
    rho = float(np.max(np.abs(poles)))
    zeta, wn, s_dom = dominant(poles, control_period)
    out: dict[str, Any] = {
        "rho": rho,
        "stable": rho < 1.0,
        "zeta": zeta,
        "wn": wn,
        "s_dom": s_dom,
        "fit_residual": law.residual,
        "poles": poles,
        "loop": loop,
    }
    try:
        out.update(margins(loop))
    except Exception:
        out.update(
            gain_margin=math.nan,
            phase_margin_deg=math.nan,
            delay_margin=math.nan,
            crossover=math.nan,
        )
    if rho < 1.0:
        x = np.linalg.solve(np.eye(len(loop.A)) - loop.A, loop.c)
        out["ss_cte"] = float(x[loop.e1])
    else:
        out["ss_cte"] = math.nan
    return out
