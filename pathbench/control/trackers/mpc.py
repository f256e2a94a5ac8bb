r"""Model predictive control in path coordinates (CasADi), on a kinematic or a dynamic model.

Reference point: the CG. Two prediction models (``model:``, sweepable):

``kinematic`` (default; the paper's) — the kinematic bicycle (Rajamani §2.2) in Frenet
coordinates along the path, ``β = atan(lr tan δ / L)`` the CG sideslip::

    ṡ    = v cos(e_ψ + β) / (1 − κ(s) e_y)
    ė_y  = v sin(e_ψ + β)
    ė_ψ  = v cos β tan δ / L − κ(s) ṡ
    δ̇    = (u − δ) / τ          (steering state: the actual angle follows the command u)

integrated with the explicit midpoint rule (RK2) over each step ``h``, the steering lag
taken exactly at the stage times. (RK4 changes the closed-loop RMS cte by 0.4 % on the
sinusoid at 35 km/h and costs 40 % more per solve.) It knows the geometry only: on the
20 m circle at 35 km/h (0.48 g) it leaves a −0.13 m steady-state cross-track error with
linear tyres, the understeer it cannot predict (a test asserts it).

``dynamic`` — the linear-tyre lateral error dynamics, the model LQR uses (Rajamani,
*Vehicle Dynamics and Control*, 2nd ed., eq. 2.45, with per-axle cornering stiffness
``cf, cr``; see :mod:`pathbench.control.trackers.lqr` for ``A`` and ``B``), the steering state
appended, and the path's yaw rate ``ψ̇_des = v κ`` as the known disturbance::

    ż = A_z z + B_z u + E_z κ,    z = [e_1, ė_1, e_2, ė_2, δ]

          ⎡A   B    ⎤         ⎡0  ⎤         ⎡B_2 v⎤
    A_z = ⎣0  −1/τ  ⎦,  B_z = ⎣1/τ⎦,  E_z = ⎣  0  ⎦,

    B_2 = [0, (cr lr − cf lf)/(m v) − v, 0, −(cf lf² + cr lr²)/(Iz v)]ᵀ

(Rajamani's ``B_2``, eq. 2.45). It is discretised exactly over ``h`` with ``κ`` held
(zero-order hold: the matrix exponential of ``[[A_z, B_z, E_z], [0, 0, 0]] h``), per
0.25 m/s band of speed like the LQR's gain schedule (below 1 m/s the 1 m/s model: it is
singular at v = 0); ``(A_d, B_d, E_d)`` enter the built problem as parameters, so one
problem serves every speed and vehicle. The state is measured as LQR measures it:
``ė_1 = v_y cos e_2 + v sin e_2``, ``ė_2 = r − v κ``. With ``τ = 0`` the command acts at
once (the 4-state model, ``δ`` following ``u``).

In both models ``τ = steer_tau + steer_delay`` of the nominal vehicle (the transport delay
folded into the lag), ``δ_0`` the measured road-wheel angle, and the curvature ``κ_k``
previewed at ``s + v (k + ½) h`` along the horizon. Without the steering state the paper's
MPC, which assumes the command acts at once, is poorly damped and diverges at 20 km/h on
the e2o's actuators (measured: RMS cte 0.31 m on the kinematic plant, divergence on the
dynamic one).

Decision variables: the commands ``u_0 … u_{N−1}``; the states are rolled out from them
(single shooting: each SQP iteration's QP has only N variables). Cost (the paper's, on the
commands; the same for both models)::

    Σ_{k=1..N} (w_cte e_y,k² + w_psi e_ψ,k²) + Σ_k w_delta u_k² + Σ_k w_ddelta (u_k − u_{k−1})²

with ``u_{−1}`` the previous command; hard constraints ``|u_k| ≤ δ_max`` and
``|u_k − u_{k−1}| ≤ rate · Δ`` (``Δ`` the control period for the first step, the
horizon step ``h`` after), so the issued commands respect the steering rate.

The problem is built **once** per process and shape (model and horizon): the state,
previous command, speed, weights, vehicle figures, previewed curvature and the bounds
are all inputs. It is solved every control period, warm-started from the previous solution
shifted by one control period. The cost is a sum of squared residuals ``r(u)``, so a
Gauss–Newton step needs no second derivatives: ``H = 2 JᵀJ`` (positive definite with
``w_delta`` or ``w_ddelta`` > 0, no convexification needed) and ``∇f = 2 Jᵀ r``, and each
iteration solves one condensed N-variable QP. Four solvers:

* ``solver: sqp`` (default) — one Gauss–Newton iteration per control step from the shifted
  previous solution, the real-time iteration (RTI) of acados:
  :mod:`pathbench.control.trackers.mpc_kernel` compiled by numba — the rollout and its
  sensitivities (derived by hand; tested against CasADi's automatic derivatives), ``JᵀJ``
  from the structure of ``J``, and the QP by a dense Goldfarb–Idnani dual active-set method
  (:mod:`pathbench.control.trackers.mpc_qp`; tested against qpOASES). For the dynamic model,
  whose residuals are linear in ``u``, the one iteration is the exact solution; for the
  kinematic model its closed loop is that of the converged SQP to 0.0006 % RMS cte on every
  cell of the paper's grid (4 courses × 3 speeds, on the path and 0.5 m off) and to 0.007 %
  at the corners of the tuning box (measured; the issue's criterion for adopting it was 1 %;
  a test checks 1 % on the sinusoid). The name is the fast solver's of before: a job's
  random streams (noise, sensors) are drawn from its spec, so a new default name would have
  redrawn every MPC job's noise.
* ``solver: sqp_converged`` — the same step iterated until the last step is below 1e-5 rad
  (at least two iterations, at most eight), the converged Gauss–Newton solution.
* ``solver: qrqp`` — the SQP as it was before (issue 30): two iterations of CasADi's
  ``qrqp`` sparse active-set QP per call, the warm-start shift, the stationarity residual
  and the constraint violation in one CasADi Function **compiled to C**
  (:mod:`pathbench.core.codegen`; interpreted when no C compiler is found), up to four calls.
  Kept as the reference of the compiled step (their closed loops agree to 1e-7 m) and for
  ``make bench``'s A/B.
* ``solver: ipopt`` — interior point (IPOPT), the paper's choice; the reference.

For every fast solver the QP's stationarity residual must be below 1e-4 and the result
finite and feasible (``sqp_converged``, ``qrqp``: converged too), else the step counts as
non-converged.

Tuning ranges (``Params`` metadata, used by ``pathbench study``): w_cte and w_psi 1–100,
w_ddelta 5–500, a factor 10 around the defaults like every tracker's. That box is also where
the Gauss–Newton iteration converges (measured with ``qrqp`` before issue 30): beyond it
(e.g. w_cte 476, w_psi 183, w_ddelta 0.18) the full-step
Gauss–Newton iteration oscillates (median last step 0.03 rad), nearly every step falls back
to IPOPT, and a run costs 10× more for an RMS cte within 0.2 % (measured on the 20 m circle
at 35 km/h).

A failed or non-converged solve never stops the run: with a fast solver the step
is solved again with IPOPT (counted in ``solver_fallbacks``); if that fails
too, the previous plan shifted to the current time is applied (counted in
``solver_failures``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from pathbench.control.trackers import mpc_kernel
from pathbench.control.trackers.base import TRACKERS, Observation, Tracker
from pathbench.control.trackers.lqr import SPEED_BAND, V_MIN
from pathbench.control.trackers.mpc_problem import (
    _BUILT,
    FEAS_TOL,
    GN_CALLS,
    GN_ITERS,
    GN_TOL,
    HEAD,
    KKT_TOL,
    MODEL_P,
    MODELS,
    built,
    dynamic_model,
    n_params,
    problem,
)
from pathbench.core import codegen
from pathbench.core.config import ParamError, require
from pathbench.model import path_kernels
from pathbench.model.path import Path, wrap_angle
from pathbench.model.vehicle.params import VehicleParams

__all__ = ["MODELS", "MPC", "built", "dynamic_model"]


@TRACKERS.register("mpc")
class MPC(Tracker):
    """MPC in path coordinates on the kinematic or dynamic bicycle, CasADi, built once."""

    relative_cost = 4.0  # a QP per control step (compiled: ~4x a closed-form law)

    @dataclass(frozen=True)
    class Params:
        w_cte: float = field(
            default=10.0,
            metadata={
                "doc": "weight on cross-track error",
                "unit": "1/m^2",
                "tune": (1.0, 100.0, "log"),
            },
        )
        w_psi: float = field(
            default=10.0,
            metadata={
                "doc": "weight on heading error",
                "unit": "1/rad^2",
                "tune": (1.0, 100.0, "log"),
            },
        )
        w_delta: float = field(
            default=0.1, metadata={"doc": "weight on steering", "unit": "1/rad^2"}
        )
        w_ddelta: float = field(
            default=50.0,
            metadata={
                "doc": "weight on steering change per step",
                "unit": "1/rad^2",
                "tune": (5.0, 500.0, "log"),
            },
        )
        horizon: int = field(default=20, metadata={"doc": "prediction steps N", "unit": "-"})
        step: float = field(default=0.05, metadata={"doc": "prediction step h", "unit": "s"})
        model: Literal["kinematic", "dynamic"] = field(
            default="kinematic",
            metadata={"doc": "prediction model: kinematic (the paper's) or dynamic "
                             "(linear tyres, LQR's model)", "unit": ""},
        )  # fmt: skip
        solver: Literal["sqp", "sqp_converged", "qrqp", "ipopt"] = field(
            default="sqp",
            metadata={"doc": "sqp (compiled Gauss-Newton SQP, dense QP, one iteration per "
                             "step: the real-time iteration), sqp_converged (the same "
                             "iterated to convergence), qrqp (the SQP with CasADi's qrqp, the "
                             "solver before) or ipopt (the reference)", "unit": ""},
        )  # fmt: skip
        max_iter: int = field(default=100, metadata={"doc": "IPOPT iteration limit", "unit": "-"})

        def __post_init__(self) -> None:
            require(
                self, positive=("step",), non_negative=("w_cte", "w_psi", "w_delta", "w_ddelta")
            )
            if not 1 <= self.horizon <= 200:
                raise ParamError("horizon", f"must be between 1 and 200, got {self.horizon}")
            if self.max_iter < 1:
                raise ParamError("max_iter", f"must be >= 1, got {self.max_iter}")
            if self.w_cte == 0 and self.w_psi == 0:
                raise ParamError("w_cte", "w_cte and w_psi cannot both be 0")

    def __init__(self, params: object, vehicle: VehicleParams, dt: float = 0.02) -> None:
        super().__init__(params, vehicle, dt)
        p = self.params
        n = self.n = p.horizon
        self.model = p.model
        if p.solver == "qrqp":  # CasADi's step: its input arrays are the parameters' home
            step = codegen.BufferedCall(built(p.model, n)["step"])
            self._step: codegen.BufferedCall | None = step
            args = step.args
        else:
            self._step = None
            _, self._gn = mpc_kernel.compiled()
            args = [np.zeros(n) for _ in range(3)] + [np.zeros(n_params(p.model, n))]
            args += [np.zeros(n) for _ in range(4)]
            self._gn_out = [np.zeros(n) for _ in range(3)]  # u, lam_x, lam_a
            self._info = np.zeros(4)
        self._args = args
        self._ipopt: Any = None
        if p.solver == "ipopt":
            self._solver_ipopt()
        dmax = vehicle.max_steer
        rate = vehicle.max_steer_rate
        ubg = np.array([rate * (dt if k == 0 else p.step) for k in range(n)])
        for i, bound in zip((4, 5, 6, 7), (-dmax, dmax, -ubg, ubg), strict=True):
            args[i][:] = bound
        self._lbx, self._ubx, self._lbg, self._ubg = args[4], args[5], args[6], args[7]
        self._pvec = args[3]  # written in place every step
        self._pvec[4:8] = np.sqrt((p.w_cte, p.w_psi, p.w_delta, p.w_ddelta))
        m0 = len(HEAD)
        self._k0 = m0 + len(MODEL_P[p.model])
        tau = vehicle.steer_tau + vehicle.steer_delay
        if p.model == "kinematic":
            h = p.step
            self._pvec[m0 : m0 + 5] = (
                vehicle.lr,
                vehicle.wheelbase,
                h,
                math.exp(-h / tau) if tau > 0 else 0.0,
                math.exp(-h / (2 * tau)) if tau > 0 else 0.0,
            )
        self._models: dict[int, np.ndarray] = {}  # dynamic: [A_d B_d E_d] by speed band
        self._band = -1
        self._shift = min(dt / p.step, 1.0)
        self._kappa = self._pvec[self._k0 :]  # the previewed curvature (a view, written in place)
        # Gauss–Newton iterations of the compiled step: at least, at most (see _solve)
        if p.model == "dynamic" or p.solver == "sqp":
            self._iters = (1, 1)
        else:
            self._iters = (GN_ITERS["kinematic"], GN_CALLS * GN_ITERS["kinematic"])

    @property
    def compiled(self) -> bool:
        """Whether the fast step runs compiled (``qrqp``: C, else CasADi's virtual machine;
        ``sqp``/``sqp_converged``: numba, else Python)."""
        if self._step is not None:
            return self._step.fn is not built(self.model, self.n)["interpreted"]
        return self._gn is not mpc_kernel.gn_step

    def _solver_ipopt(self) -> Any:
        """The IPOPT solver (built on first use: it is the reference and the fall-back)."""
        key = ("ipopt", self.params.max_iter)
        b = _BUILT.setdefault((self.model, self.n), {})
        s = b.get(key)
        if s is None:
            import casadi as ca

            # warm-started interior point: small initial barrier, adaptive barrier update,
            # and little push away from the bounds (measured 3.9 → 2.0 ms per solve, same
            # closed loop to 1e-5 m)
            opts = {
                "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.max_iter": self.params.max_iter, "ipopt.tol": 1e-7,
                "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-4,
                "ipopt.mu_strategy": "adaptive", "ipopt.warm_start_bound_push": 1e-6,
                "ipopt.warm_start_mult_bound_push": 1e-6,
                "ipopt.warm_start_slack_bound_push": 1e-6, "error_on_fail": False,
            }  # fmt: skip
            nlp = {k: problem(self.model, self.n)[k] for k in ("x", "p", "f", "g")}
            s = b[key] = ca.nlpsol("mpc_ipopt", "ipopt", nlp, opts)
        return s

    def reset(self) -> None:
        super().reset()
        # the last accepted solution and multipliers live in the step's own input arrays
        # (qrqp: the next call warm-starts from them, shifted inside, without a copy)
        args = self._args
        self._w, self._lam_x, self._lam_g = args[0], args[1], args[2]
        for a in (self._w, self._lam_x, self._lam_g):
            a[:] = 0.0
        if self._step is None:  # the compiled step's work arrays: never the solution's
            self._gn_out = [np.zeros(self.n) for _ in range(3)]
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

    def _set_dynamic(self, v: float) -> None:
        """Write the dynamic model of speed ``v``'s band into the parameters."""
        band = int(max(v, V_MIN) / SPEED_BAND + 0.5)
        if band == self._band:
            return
        mat = self._models.get(band)
        if mat is None:
            mat = dynamic_model(self.vehicle, max(band * SPEED_BAND, V_MIN), self.params.step)
            self._models[band] = mat
        m0 = len(HEAD) + 2
        pv = self._pvec
        pv[m0 : m0 + 25] = mat[:, :5].ravel(order="F")
        pv[m0 + 25 : m0 + 30] = mat[:, 5]
        pv[m0 + 30 : m0 + 35] = mat[:, 6]
        self._band = band

    def steer(self, obs: Observation, path: Path) -> float:
        p = self.params
        ref = self.project(obs.x, obs.y, path)
        pv = self._pvec
        e_psi = wrap_angle(obs.yaw - ref.heading)
        pv[0] = ref.cte
        pv[1] = e_psi
        pv[2] = self._d_prev
        pv[8] = obs.steer
        if self.model == "kinematic":
            v = obs.vx if obs.vx > 0.1 else 0.1
        else:
            v = obs.vx if obs.vx > 0.0 else 0.0
            self._set_dynamic(v)
            pv[9] = obs.vy * math.cos(e_psi) + v * math.sin(e_psi)
            pv[10] = obs.yaw_rate - v * ref.curvature
            v = v if v > 0.1 else 0.1
        pv[3] = v
        path_kernels.compiled()["preview"](
            path._gs, path._gk, path._meta, ref.s, v * p.step, self._kappa
        )
        sol = self._solve(p.solver if p.solver in ("ipopt", "qrqp") else "gn")
        if sol is None and p.solver != "ipopt":
            self.fallbacks += 1
            sol = self._solve("ipopt")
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
            if self._step is None and sol[0] is self._gn_out[0]:
                # the compiled step's result: swap it in (the old arrays are the next work)
                self._gn_out = [self._w, self._lam_x, self._lam_g]
                self._w, self._lam_x, self._lam_g = sol
            else:
                self._w[:], self._lam_x[:], self._lam_g[:] = sol
            self._plan = self._w
            self._plan_age = 0.0
            delta = float(self._w[0])
        # issue exactly within the hard constraints (solvers meet them to ~1e-8)
        lim = self._ubg[0]
        delta = min(max(delta, self._d_prev - lim), self._d_prev + lim)
        delta = min(max(delta, self._lbx[0]), self._ubx[0])
        self._d_prev = delta
        return delta

    def _solve(self, kind: str) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Solve from the warm start; ``None`` if the solver failed or did not converge."""
        self.solves += 1
        if kind == "ipopt":
            solver = self._solver_ipopt()
            res = solver(
                x0=self._warm(self._w),
                p=self._pvec,
                lbx=self._lbx,
                ubx=self._ubx,
                lbg=self._lbg,
                ubg=self._ubg,
                lam_x0=self._warm(self._lam_x),
                lam_g0=self._warm(self._lam_g),
            )
            ok = bool(solver.stats().get("success", False))
            w = np.asarray(res["x"]).ravel()
            if not ok or not np.all(np.isfinite(w)):
                return None
            return w, np.asarray(res["lam_x"]).ravel(), np.asarray(res["lam_g"]).ravel()
        if kind == "gn":
            return self._solve_gn()
        # Gauss–Newton SQP: up to GN_CALLS calls, the first from the shifted previous
        # solution, each next one continuing from the last (with the multipliers reset
        # when the last QP did not reach stationarity: measured once in a 1310-step run on
        # the 20 m circle, qrqp stopping with a zero step at a residual of 1.1)
        fn = self._step
        args, out = fn.args, fn.out  # args[0:3] hold the last accepted solution
        args[8][0] = self._shift
        linear = self.model == "dynamic"
        saved = None
        for _ in range(GN_CALLS):
            if fn():
                return self._restore(saved)
            u_out, last, kkt, viol = out[0], out[3][0], out[4][0], out[5][0]
            if not (math.isfinite(last) and math.isfinite(kkt) and math.isfinite(viol)):
                return self._restore(saved)
            if (linear or last < GN_TOL) and kkt < KKT_TOL:
                break
            if saved is None:  # continuing overwrites the warm start: keep it for IPOPT
                saved = (args[0].copy(), args[1].copy(), args[2].copy())
            args[0][:] = u_out
            if kkt < KKT_TOL:  # converging: continue with the active set reached
                args[1][:], args[2][:] = out[1], out[2]
            else:  # the warm-started active set led the QP astray: start it cold
                args[1][:] = 0.0
                args[2][:] = 0.0
            args[8][0] = 0.0
        else:
            return self._restore(saved)
        if viol > FEAS_TOL:
            return self._restore(saved)
        return u_out, out[1], out[2]

    def _solve_gn(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The compiled Gauss–Newton step (:func:`mpc_kernel.gn_step`) from the shifted
        previous solution; ``None`` unless it converged (the kinematic model: the last step
        below :data:`GN_TOL` with ``sqp_converged``), the QP reached stationarity and the result
        is finite and feasible."""
        u, lam_x, lam_a = self._gn_out
        u[:] = self._w
        lo, hi = self._iters
        status = self._gn(
            0 if self.model == "kinematic" else 1, u, self._pvec, self._lbx, self._ubx,
            self._lbg, self._ubg, self._shift, lo, hi, GN_TOL, lam_x, lam_a, self._info,
        )  # fmt: skip
        last, kkt, viol = self._info[0], self._info[1], self._info[2]
        if status != 0 or not (math.isfinite(last) and math.isfinite(kkt) and viol <= FEAS_TOL):
            return None
        if kkt >= KKT_TOL or (lo < hi and last >= GN_TOL):
            return None
        return u, lam_x, lam_a

    def _restore(self, saved: tuple[np.ndarray, ...] | None) -> None:
        """Put back the last accepted solution (if continuing overwrote it); ``None``."""
        if saved is not None:
            self._w[:], self._lam_x[:], self._lam_g[:] = saved
        return None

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
