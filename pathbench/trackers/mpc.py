r"""Model predictive control on the kinematic bicycle in path coordinates (CasADi).

Reference point: the CG. Prediction model (kinematic bicycle, Rajamani §2.2, in
Frenet coordinates along the path; ``β = atan(lr tan δ / L)`` the CG sideslip)::

    ṡ    = v cos(e_ψ + β) / (1 − κ(s) e_y)
    ė_y  = v sin(e_ψ + β)
    ė_ψ  = v cos β tan δ / L − κ(s) ṡ
    δ̇    = (u − δ) / τ          (steering state: the actual angle follows the command u)

with ``τ = steer_tau + steer_delay`` of the nominal vehicle (the transport delay
folded into the lag) and ``δ_0`` the measured road-wheel angle. Without this
steering state the paper's MPC, which assumes the command acts at once, is
poorly damped and diverges at 20 km/h on the e2o's actuators (measured: RMS cte
0.31 m on the kinematic plant, divergence on the dynamic one).

with the curvature ``κ_k`` previewed at ``s + v k h`` along the horizon, and
the explicit midpoint rule (RK2) over each step ``h``, the steering lag taken
exactly at the stage times. (RK4 changes the closed-loop RMS cte by 0.4 % on
the sinusoid at 35 km/h and costs 40 % more per solve.) Decision variables: the
commands ``u_0 … u_{N−1}``; the states are rolled out from them (single
shooting: each SQP iteration's QP has only N variables). Cost (the paper's, on the
commands)::

    Σ_{k=1..N} (w_cte e_y,k² + w_psi e_ψ,k²) + Σ_k w_delta u_k² + Σ_k w_ddelta (u_k − u_{k−1})²

with ``u_{−1}`` the previous command; hard constraints ``|u_k| ≤ δ_max`` and
``|u_k − u_{k−1}| ≤ rate · Δ`` (``Δ`` the control period for the first step, the
horizon step ``h`` after), so the issued commands respect the steering rate.

The problem is built **once** (per process and problem shape: a worker reuses it
for every job with the same vehicle geometry, steering limits, horizon and
rates) with the current state, previous command, speed, weights and previewed
curvature as parameters, and solved every control
period, warm-started in primal and dual variables from the previous solution
shifted by one control period. Two solvers:

* ``solver: sqp`` (default) — a Gauss–Newton SQP: the cost is a sum of squared
  residuals ``r(u)``, so ``H = 2 JᵀJ`` (positive semi-definite, no
  convexification needed) and ``∇f = 2 Jᵀ r`` come from one generated CasADi
  Function, and each iteration solves one N-variable QP with CasADi's ``qrqp``
  active-set solver, warm-started. Two full-step iterations are unrolled into a
  single CasADi Function (usually one call per control period; up to four,
  each continuing from the last); the result is accepted once the last step is
  below 1e-5 rad and the QP's stationarity residual below 1e-4 (measured median
  first step 2.5e-3 rad, second 6e-7 rad on the sinusoid at 35 km/h) and it is
  finite and feasible, else it counts as non-converged.
* ``solver: ipopt`` — interior point (IPOPT), the paper's choice; the reference.

Tuning ranges (``Params`` metadata, used by ``pathbench study``): w_cte and w_psi 1–100,
w_ddelta 5–500, a factor 10 around the defaults like every tracker's. That box is also where
the fast solver converges: beyond it (e.g. w_cte 476, w_psi 183, w_ddelta 0.18) the full-step
Gauss–Newton iteration oscillates (median last step 0.03 rad), nearly every step falls back
to IPOPT, and a run costs 10× more for an RMS cte within 0.2 % (measured on the 20 m circle
at 35 km/h).

A failed or non-converged solve never stops the run: in ``sqp`` mode the step
is solved again with IPOPT (counted in ``solver_fallbacks``); if that fails
too, the previous plan shifted to the current time is applied (counted in
``solver_failures``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from pathbench.config import ParamError, require
from pathbench.path import Path, wrap_angle
from pathbench.trackers.base import TRACKERS, Observation, Tracker
from pathbench.vehicle.params import VehicleParams


def _build_problem(vehicle: VehicleParams, n: int, h: float) -> dict[str, Any]:
    """The NLP ``{x, p, f, g}`` for horizon ``n`` and step ``h`` (single shooting).

    ``x = u`` (the ``n`` commands); ``p = [e_y0, e_ψ0, u_prev, v, w_cte, w_psi, w_delta,
    w_ddelta, δ0, κ_0 … κ_{n−1}]``; ``g = [u_k − u_{k−1}]`` (rate constraints). The states
    are eliminated (rolled out with RK4), which keeps the QP of each SQP iteration at
    ``n`` variables — about 10x faster with qrqp than multiple shooting here.
    """
    import casadi as ca  # deferred: a slow import, needed only by MPC jobs

    lr, wb = vehicle.lr, vehicle.wheelbase
    tau = vehicle.steer_tau + vehicle.steer_delay
    decay = math.exp(-h / tau) if tau > 0 else 0.0
    half = math.exp(-h / (2 * tau)) if tau > 0 else 0.0
    u = ca.SX.sym("u", n)  # steering commands
    p = ca.SX.sym("p", 9 + n)
    ey, ep, u_prev, v = p[0], p[1], p[2], p[3]
    w_cte, w_psi, w_d, w_dd = p[4], p[5], p[6], p[7]
    da = p[8]
    kap = p[9 : 9 + n]

    def f(e_y: Any, e_p: Any, delta: Any, k: Any) -> tuple[Any, Any]:
        beta = ca.atan(lr * ca.tan(delta) / wb)
        sdot = v * ca.cos(e_p + beta) / (1 - k * e_y)
        return v * ca.sin(e_p + beta), v * ca.cos(beta) * ca.tan(delta) / wb - k * sdot

    g = []
    res = []  # least-squares residuals: cost = sum(res**2)
    c_prev = u_prev
    for k in range(n):
        # midpoint rule over one step; the actual angle follows the command with the lag
        d_mid = u[k] + (da - u[k]) * half
        d_end = u[k] + (da - u[k]) * decay
        k1 = f(ey, ep, da, kap[k])
        k2 = f(ey + h / 2 * k1[0], ep + h / 2 * k1[1], d_mid, kap[k])
        ey = ey + h * k2[0]
        ep = ep + h * k2[1]
        da = d_end
        g.append(u[k] - c_prev)
        res += [ca.sqrt(w_cte) * ey, ca.sqrt(w_psi) * ep, ca.sqrt(w_d) * u[k],
                ca.sqrt(w_dd) * (u[k] - c_prev)]  # fmt: skip
        c_prev = u[k]
    r = ca.vertcat(*res)
    return {"x": u, "p": p, "f": ca.sumsqr(r), "g": ca.vertcat(*g), "r": r}


#: problems and solvers built in this process, by everything they depend on
_BUILT: dict[tuple[Any, ...], dict[str, Any]] = {}

GN_ITERS = 2  #: Gauss–Newton iterations per call (the warm start is close)
GN_CALLS = 4  #: calls before falling back to IPOPT (active-set changes need more)
GN_TOL = 1e-5  #: the last step must be below this [rad] for the solution to be accepted
FEAS_TOL = 1e-6  #: constraint violation accepted from a QP solution [rad] (then clipped)
KKT_TOL = 1e-4  #: stationarity residual accepted (a failed QP inside the step shows here)


@TRACKERS.register("mpc")
class MPC(Tracker):
    """Kinematic-bicycle MPC in path coordinates, CasADi, built once per run."""

    relative_cost = 10.0  # a QP per control step (measured: ~10x a closed-form law)

    @dataclass(frozen=True)
    class Params:
        w_cte: float = field(
            default=10.0,
            metadata={"doc": "weight on cross-track error [1/m^2]", "tune": (1.0, 100.0, "log")},
        )
        w_psi: float = field(
            default=10.0,
            metadata={"doc": "weight on heading error [1/rad^2]", "tune": (1.0, 100.0, "log")},
        )
        w_delta: float = field(default=0.1, metadata={"doc": "weight on steering [1/rad^2]"})
        w_ddelta: float = field(
            default=50.0,
            metadata={
                "doc": "weight on steering change per step [1/rad^2]",
                "tune": (5.0, 500.0, "log"),
            },
        )
        horizon: int = field(default=20, metadata={"doc": "prediction steps N"})
        step: float = field(default=0.05, metadata={"doc": "prediction step h [s]"})
        solver: Literal["sqp", "ipopt"] = field(
            default="sqp", metadata={"doc": "sqp (fast, qrqp) or ipopt (reference)"}
        )
        max_iter: int = field(default=100, metadata={"doc": "IPOPT iteration limit"})

        def __post_init__(self) -> None:
            require(self, positive=("step",), non_negative=("w_cte", "w_psi", "w_delta",
                                                              "w_ddelta"))  # fmt: skip
            if not 1 <= self.horizon <= 200:
                raise ParamError("horizon", f"must be between 1 and 200, got {self.horizon}")
            if self.max_iter < 1:
                raise ParamError("max_iter", f"must be >= 1, got {self.max_iter}")
            if self.w_cte == 0 and self.w_psi == 0:
                raise ParamError("w_cte", "w_cte and w_psi cannot both be 0")

    def __init__(self, params: object, vehicle: VehicleParams, dt: float = 0.02) -> None:
        super().__init__(params, vehicle, dt)
        p = self.params
        n = p.horizon
        self.n = n
        # everything the built functions depend on (weights are parameters): solvers built
        # for one job are reused by the next job of the same shape in this process
        veh = vehicle
        self._key = (veh.lr, veh.wheelbase, veh.steer_tau, veh.steer_delay, veh.max_steer,
                     veh.max_steer_rate, n, p.step, dt, p.max_iter)  # fmt: skip
        self._built = _BUILT.setdefault(self._key, {})
        if "nlp" not in self._built:
            self._built["nlp"] = _build_problem(vehicle, n, p.step)
        self._nlp = self._built["nlp"]
        dmax = vehicle.max_steer
        self._lbx = np.full(n, -dmax)
        self._ubx = np.full(n, dmax)
        rate = vehicle.max_steer_rate
        self._ubg = np.array([rate * (dt if k == 0 else p.step) for k in range(n)])
        self._lbg = -self._ubg
        self._solvers: dict[str, Any] = self._built.setdefault("solvers", {})
        if p.solver == "ipopt":
            self._solver("ipopt")
        else:
            self._build_gauss_newton()
        self._pvec = np.zeros(9 + n)
        self._pvec[4:8] = (p.w_cte, p.w_psi, p.w_delta, p.w_ddelta)
        self._shift = min(dt / p.step, 1.0)
        self._preview_k = np.arange(n) + 0.5  # curvature at the middle of each step

    def _solver(self, kind: str) -> Any:
        """The IPOPT solver (built on first use: it is the reference and the fall-back)."""
        s = self._solvers.get(kind)
        if s is None:
            import casadi as ca

            p = self.params
            # warm-started interior point: small initial barrier, adaptive barrier update,
            # and little push away from the bounds (measured 3.9 → 2.0 ms per solve, same
            # closed loop to 1e-5 m)
            opts = {
                "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.max_iter": p.max_iter, "ipopt.tol": 1e-7,
                "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-4,
                "ipopt.mu_strategy": "adaptive", "ipopt.warm_start_bound_push": 1e-6,
                "ipopt.warm_start_mult_bound_push": 1e-6,
                "ipopt.warm_start_slack_bound_push": 1e-6, "error_on_fail": False,
            }  # fmt: skip
            nlp = {k: self._nlp[k] for k in ("x", "p", "f", "g")}
            s = ca.nlpsol("mpc_ipopt", "ipopt", nlp, opts)
            self._solvers[kind] = s
        return s

    def _build_gauss_newton(self) -> None:
        """Gauss–Newton SQP as one CasADi Function (a single call per control step).

        ``H = 2 JᵀJ``, ``∇f = 2 Jᵀ r`` and the constraint values come from one SX
        Function; ``GN_ITERS`` iterations, each one ``qrqp`` QP warm-started in its
        multipliers, are unrolled into one MX Function, so Python calls CasADi once.
        """
        if "gn_step" in self._built:
            self._gn_step = self._built["gn_step"]
            return
        import casadi as ca

        x, p, r, g = self._nlp["x"], self._nlp["p"], self._nlp["r"], self._nlp["g"]
        n = self.n
        # residuals and their (sparse) Jacobian in SX; JᵀJ is formed at run time in MX,
        # a sparse product — forming it symbolically costs ~4x more instructions
        jr = ca.Function("mpc_jr", [x, p], [ca.jacobian(r, x), r, g])
        a = ca.DM(ca.Function("a", [x, p], [ca.jacobian(g, x)])(np.zeros(n), np.zeros(p.numel())))
        h_sp = ca.Sparsity.dense(n, n)

        def gn(uu: Any, pp: Any) -> tuple[Any, Any, Any]:
            jj, rr, gg = jr(uu, pp)
            return ca.densify(2 * ca.mtimes(jj.T, jj)), 2 * ca.mtimes(jj.T, rr), gg

        qp = ca.conic("mpc_qp", "qrqp", {"h": h_sp, "a": a.sparsity()},
                      {"print_iter": False, "print_header": False, "print_info": False,
                       "error_on_fail": False, "max_iter": 100})  # fmt: skip
        u0 = ca.MX.sym("u0", n)
        pm = ca.MX.sym("p", p.numel())
        lx = ca.MX.sym("lam_x", n)
        la = ca.MX.sym("lam_a", n)
        lbx, ubx = ca.DM(self._lbx), ca.DM(self._ubx)
        lbg, ubg = ca.DM(self._lbg), ca.DM(self._ubg)
        u, lam_x, lam_a, step, kkt = u0, lx, la, None, None
        for _ in range(GN_ITERS):
            hh, gg, gv = gn(u, pm)
            sol = qp(h=hh, g=gg, a=a, lbx=lbx - u, ubx=ubx - u, lba=lbg - gv, uba=ubg - gv,
                     lam_x0=lam_x, lam_a0=lam_a)  # fmt: skip
            step = sol["x"]
            u = u + step
            lam_x, lam_a = sol["lam_x"], sol["lam_a"]
            # stationarity of this QP's solution, H Δ + g + λx + Aᵀλa (CasADi's signs):
            # a QP that failed inside the step shows here
            kkt = ca.mmax(ca.fabs(ca.mtimes(hh, step) + gg + lam_x + ca.mtimes(a.T, lam_a)))
        self._gn_step = ca.Function("mpc_sqp", [u0, pm, lx, la],
                                    [u, lam_x, lam_a, ca.mmax(ca.fabs(step)), kkt])  # fmt: skip
        self._built["gn_step"] = self._gn_step

    def reset(self) -> None:
        super().reset()
        n = self.n
        self._w = np.zeros(n)
        self._lam_x = np.zeros(n)
        self._lam_g = np.zeros(n)
        self._d_prev = 0.0
        self._plan: np.ndarray | None = None
        self._plan_age = 0.0
        self.fallbacks = 0
        self.failures = 0
        self.solves = 0

    def _warm(self, a: np.ndarray) -> np.ndarray:
        """Shift a plan by ``dt/h`` of a step (linear interpolation; the last value held)."""
        out = np.empty_like(a)
        out[:-1] = a[:-1] + self._shift * (a[1:] - a[:-1])
        out[-1] = a[-1]
        return out

    def steer(self, obs: Observation, path: Path) -> float:
        p = self.params
        n = self.n
        ref = self.project(obs.x, obs.y, path)
        v = obs.vx if obs.vx > 0.1 else 0.1
        pv = self._pvec
        pv[0] = ref.cte
        pv[1] = wrap_angle(obs.yaw - ref.heading)
        pv[2] = self._d_prev
        pv[3] = v
        pv[8] = obs.steer
        pv[9:] = path.curvature_preview(ref.s + v * p.step * self._preview_k)
        x0 = self._warm(self._w)
        lam_x0 = self._warm(self._lam_x)
        lam_g0 = self._warm(self._lam_g)
        kind = p.solver
        sol = self._solve(kind, x0, lam_x0, lam_g0)
        if sol is None and kind == "sqp":
            self.fallbacks += 1
            sol = self._solve("ipopt", x0, lam_x0, lam_g0)
            if sol is not None:
                # interior-point multipliers are never exactly zero: drop the tiny ones,
                # or the active-set QP would start with every constraint active
                for lam in sol[1:]:
                    lam[np.abs(lam) < 1e-6] = 0.0
        if sol is None:
            self.failures += 1
            self._plan_age += self.dt
            delta = self._from_plan()
        else:
            self._w, self._lam_x, self._lam_g = sol
            self._plan = self._w[:n].copy()
            self._plan_age = 0.0
            delta = float(self._w[0])
        # issue exactly within the hard constraints (solvers meet them to ~1e-8)
        lim = self._ubg[0]
        delta = min(max(delta, self._d_prev - lim), self._d_prev + lim)
        delta = min(max(delta, self._lbx[0]), self._ubx[0])
        self._d_prev = delta
        return delta

    def _solve(self, kind: str, x0: np.ndarray, lam_x0: np.ndarray,
               lam_g0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:  # fmt: skip
        """Solve from the warm start; ``None`` if the solver failed or did not converge."""
        self.solves += 1
        if kind == "ipopt":
            solver = self._solver("ipopt")
            res = solver(x0=x0, p=self._pvec, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg,
                         ubg=self._ubg, lam_x0=lam_x0, lam_g0=lam_g0)  # fmt: skip
            ok = bool(solver.stats().get("success", False))
            w = np.asarray(res["x"]).ravel()
            if not ok or not np.all(np.isfinite(w)):
                return None
            return w, np.asarray(res["lam_x"]).ravel(), np.asarray(res["lam_g"]).ravel()
        # Gauss–Newton SQP: GN_ITERS full steps per call, up to GN_CALLS calls, each
        # continuing from the last; accepted once the last step is below GN_TOL, the
        # stationarity residual below KKT_TOL, and the result finite and feasible
        u, lam_x, lam_a = x0, lam_x0, lam_g0
        for _ in range(GN_CALLS):
            u, lam_x, lam_a, last, kkt = self._gn_step(u, self._pvec, lam_x, lam_a)
            u = np.asarray(u).ravel()
            if not np.all(np.isfinite(u)):
                return None
            if float(last) < GN_TOL and float(kkt) < KKT_TOL:
                break
        else:
            return None
        du = np.diff(np.concatenate([[self._pvec[2]], u]))
        if (np.any(np.abs(u) > self._ubx + FEAS_TOL) or np.any(du > self._ubg + FEAS_TOL)
                or np.any(du < self._lbg - FEAS_TOL)):  # fmt: skip
            return None
        return u, np.asarray(lam_x).ravel(), np.asarray(lam_a).ravel()

    def _from_plan(self) -> float:
        """The previous plan's steering at the current time (last value past its end)."""
        if self._plan is None:
            return self._d_prev
        idx = self._plan_age / self.params.step
        i = int(idx)
        if i >= self.n - 1:
            return float(self._plan[-1])
        frac = idx - i
        val = self._plan[i] + frac * (self._plan[i + 1] - self._plan[i])
        # respect the rate limit relative to the previous command
        lim = self.vehicle.max_steer_rate * self.dt
        return float(min(max(val, self._d_prev - lim), self._d_prev + lim))

    def stats(self) -> dict[str, float]:
        return {"solver_fallbacks": float(self.fallbacks), "solver_failures": float(self.failures)}
