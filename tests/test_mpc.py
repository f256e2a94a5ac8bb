"""MPC: fast mode agrees with IPOPT and with the previous solver (CasADi's qrqp), the real-time
iteration with the SQP, hard constraints hold, failures fall back; the dynamic model removes
the kinematic model's steady-state error and its first move is the dense least-squares
solution of its own QP; compiled and interpreted solvers give one closed loop."""

from __future__ import annotations

import numpy as np
import pytest

from pathbench.control.observation import Observation
from pathbench.control.trackers import TRACKERS
from pathbench.control.trackers.mpc import dynamic_model
from pathbench.core import codegen
from pathbench.core.errors import ConfigError
from pathbench.model.courses import build_course
from pathbench.model.vehicle.params import VEHICLES
from tests.conftest import run


@pytest.fixture(scope="module")
def sinusoid_runs():
    veh = VEHICLES.get("e2o")
    return {s: run("sinusoid", veh, "mpc", 35.0, {"solver": s}, initial_offset=0.5)
            for s in ("sqp", "ipopt", "qrqp", "sqp_converged")}  # fmt: skip


def test_fast_mode_agrees_with_ipopt(sinusoid_runs):
    fast, ref = sinusoid_runs["sqp"].metrics, sinusoid_runs["ipopt"].metrics
    assert sinusoid_runs["sqp"].status == sinusoid_runs["ipopt"].status == "ok"
    assert fast["rms_cte"] == pytest.approx(ref["rms_cte"], rel=0.05)
    # in fact the two closed loops are the same to well below a millimetre
    diff = np.abs(sinusoid_runs["sqp"].trace["cte"] - sinusoid_runs["ipopt"].trace["cte"])
    assert diff.max() < 1e-3
    assert fast["solver_failures"] == 0


def test_the_compiled_sqp_is_casadis_qrqp_sqp_and_one_iteration_is_within_a_percent(
    sinusoid_runs,
):
    """The dense Goldfarb–Idnani QP and the hand-derived sensitivities converge to the same
    Gauss–Newton solution as CasADi's qrqp on its automatic derivatives (the previous
    solver); one iteration per step (the default, the real-time iteration) stays within 1 %
    RMS cte of it."""
    new, old, rti = (sinusoid_runs[k] for k in ("sqp_converged", "qrqp", "sqp"))
    assert new.status == old.status == rti.status == "ok"
    # to the Gauss–Newton tolerance (the last step below 1e-5 rad, quadratic convergence)
    assert np.abs(new.trace["cte"] - old.trace["cte"]).max() < 1e-7
    assert np.abs(new.trace["steer_cmd"] - old.trace["steer_cmd"]).max() < 1e-7
    assert rti.metrics["rms_cte"] == pytest.approx(new.metrics["rms_cte"], rel=0.01)
    for res in (new, old, rti):
        assert res.metrics["solver_fallbacks"] == res.metrics["solver_failures"] == 0


def test_rate_and_angle_constraints_hold_in_the_trace(sinusoid_runs):
    veh = VEHICLES.get("e2o")
    for res in sinusoid_runs.values():
        cmd = res.trace["steer_cmd"]
        rate = np.abs(np.diff(cmd)) / np.diff(res.trace["t"])
        assert rate.max() <= veh.max_steer_rate * (1 + 1e-9)
        assert np.abs(cmd).max() <= veh.max_steer
        assert rate.max() > 0.9 * veh.max_steer_rate  # the constraint was active


def test_failures_fall_back_and_are_counted(monkeypatch):
    from pathbench.control.trackers import mpc_kernel

    veh = VEHICLES.get("e2o")
    cls = TRACKERS.get("mpc")

    def broken(model, u, *args):  # the fast step returns NaN
        u[:] = np.nan
        args[-1][:] = np.nan
        return 0

    monkeypatch.setattr(mpc_kernel, "compiled", lambda: (None, broken))
    res = run("lane_change", veh, "mpc", 20.0)
    assert res.status == "ok"
    n_ctrl = len(res.trace)
    assert res.metrics["solver_fallbacks"] == n_ctrl  # every step re-solved with IPOPT
    assert res.metrics["solver_failures"] == 0

    def ipopt_fails(self, kind):
        return None

    monkeypatch.setattr(cls, "_solve", ipopt_fails)
    res = run("straight", veh, "mpc", 20.0)
    assert res.metrics["solver_failures"] == len(res.trace)  # the previous plan was applied


@pytest.mark.parametrize(
    ("params", "needle"),
    [({"horizon": 0}, "horizon: must be between 1 and 200"),
     ({"step": 0}, "step: must be > 0"),
     ({"solver": "osqp"}, "solver: expected one of sqp, sqp_converged, qrqp, ipopt"),
     ({"model": "dynamc"}, "model: expected one of kinematic, dynamic"),
     ({"w_cte": 0, "w_psi": 0}, "cannot both be 0"),
     ({"horizn": 10}, "horizn: unknown parameter (did you mean 'horizon'?)")],
)  # fmt: skip
def test_bad_parameters(params, needle):
    with pytest.raises(ConfigError) as exc:
        TRACKERS.get("mpc")(params, VEHICLES.get("e2o"))
    assert needle in str(exc.value)


def test_dynamic_model_removes_the_steady_state_error():
    """20 m circle at 35 km/h (0.48 g), linear tyres, default actuators: the dynamic model
    (LQR's model information) leaves < 0.02 m, as LQR with feed-forward does; the
    kinematic model, which cannot predict the understeer, leaves about -0.13 m."""
    lin = VEHICLES.get("e2o").replace(tire="linear")
    kin = run("circle", lin, "mpc", 35.0, {"model": "kinematic"})
    dyn = run("circle", lin, "mpc", 35.0, {"model": "dynamic"})
    assert kin.status == dyn.status == "ok"
    assert abs(dyn.metrics["ss_cte"]) < 0.02
    assert -0.16 < kin.metrics["ss_cte"] < -0.10
    assert dyn.metrics["solver_fallbacks"] == dyn.metrics["solver_failures"] == 0


def test_dynamic_model_is_the_exact_zero_order_hold():
    """[A_d B_d E_d] against a fine Euler integration of the continuous model (κ held)."""
    from pathbench.control.trackers.lqr import error_model

    veh = VEHICLES.get("e2o")
    v, h = 8.0, 0.05
    ad_bd_ed = dynamic_model(veh, v, h)
    a, b = error_model(veh, v)
    m, iz, lf, lr, cf, cr = veh.mass, veh.iz, veh.lf, veh.lr, veh.cf, veh.cr
    b2 = np.array([0, (cr * lr - cf * lf) / (m * v) - v, 0, -(cf * lf**2 + cr * lr**2) / (iz * v)])
    tau = veh.steer_tau + veh.steer_delay
    z0, u, kap = np.array([0.3, -0.1, 0.05, 0.02, 0.01]), 0.04, 0.02
    z = z0.copy()
    n = 200_000
    for _ in range(n):  # explicit Euler, 2e5 sub-steps: O(h/n) error
        dz = np.empty(5)
        dz[:4] = a @ z[:4] + b[:, 0] * z[4] + b2 * v * kap
        dz[4] = (u - z[4]) / tau
        z = z + dz * (h / n)
    pred = ad_bd_ed[:, :5] @ z0 + ad_bd_ed[:, 5] * u + ad_bd_ed[:, 6] * kap
    np.testing.assert_allclose(pred, z, atol=2e-6)


def test_dynamic_first_move_is_the_dense_least_squares_solution():
    """Unconstrained (a small state), the first move of the dynamic MPC equals the first
    element of the dense least-squares solution of the same horizon problem, built here
    from [A_d B_d E_d]; and it is linear in the state (the LQR-like gain of the horizon)."""
    veh = VEHICLES.get("e2o")
    path = build_course("straight").path
    trk = TRACKERS.get("mpc")({"model": "dynamic"}, veh, 0.02)
    p = trk.params
    n, v = p.horizon, 10.0

    def first_move(e1: float, de1: float, e2: float, de2: float, delta: float) -> float:
        trk.reset()
        vy = (de1 - v * np.sin(e2)) / np.cos(e2)  # ė1 = v_y cos e2 + v sin e2
        obs = Observation(x=5.0, y=e1, yaw=e2, vx=v, vy=vy, yaw_rate=de2, steer=delta)
        return trk.steer(obs, path)

    mat = dynamic_model(veh, round(v / 0.25) * 0.25, p.step)
    ad, bd = mat[:, :5], mat[:, 5]
    z0 = np.array([2e-3, 1e-3, -1e-3, 2e-4, 1e-4])
    # residuals r = M U + c: weighted e1, e2 at steps 1..N, then u_k, then u_k - u_{k-1}
    rows_m, rows_c = [], []
    phi, gam = np.eye(5), np.zeros((5, n))
    for k in range(n):
        gam = ad @ gam
        gam[:, k] += bd
        phi = ad @ phi
        for idx, w in ((0, p.w_cte), (2, p.w_psi)):
            rows_m.append(np.sqrt(w) * gam[idx])
            rows_c.append(np.sqrt(w) * (phi[idx] @ z0))
    rows_m += list(np.sqrt(p.w_delta) * np.eye(n))
    rows_c += [0.0] * n
    diff = np.eye(n) - np.eye(n, k=-1)
    rows_m += list(np.sqrt(p.w_ddelta) * diff)
    rows_c += [0.0] * n  # u_{-1} = 0
    u_star = np.linalg.lstsq(np.array(rows_m), -np.array(rows_c), rcond=None)[0]
    got = first_move(*map(float, z0))
    assert abs(got) < 0.5 * veh.max_steer_rate * 0.02  # the constraints are not active
    assert got == pytest.approx(u_star[0], abs=1e-9)
    assert first_move(*map(float, 2 * z0)) == pytest.approx(2 * got, abs=1e-9)


@pytest.mark.parametrize("model", ["kinematic", "dynamic"])
def test_compiled_and_interpreted_give_the_same_closed_loop(model, monkeypatch):
    """CasADi's qrqp step compiled to C and on CasADi's virtual machine."""
    if codegen.compiler() is None:
        pytest.skip("no C compiler on this machine")
    veh = VEHICLES.get("e2o")
    par = {"model": model, "solver": "qrqp"}
    fast = run("sinusoid", veh, "mpc", 35.0, par, initial_offset=0.5)
    monkeypatch.setenv("PATHBENCH_COMPILE", "0")
    from pathbench.control.trackers import mpc_problem

    monkeypatch.setattr(mpc_problem, "_BUILT", {})
    slow = run("sinusoid", veh, "mpc", 35.0, par, initial_offset=0.5)
    assert TRACKERS.get("mpc")(par, veh).compiled is False
    assert fast.status == slow.status == "ok"
    assert np.abs(fast.trace["cte"] - slow.trace["cte"]).max() < 1e-9


@pytest.mark.parametrize("model", ["kinematic", "dynamic"])
def test_numba_and_python_steps_give_the_identical_closed_loop(model, monkeypatch):
    """The default step compiled by numba and run as its Python source (PATHBENCH_JIT=0):
    the same trace bit for bit (a short horizon keeps the Python run short)."""
    from pathbench.core import jit

    veh = VEHICLES.get("e2o")
    par = {"model": model, "horizon": 15}
    fast = run("lane_change", veh, "mpc", 20.0, par, initial_offset=0.5)
    assert TRACKERS.get("mpc")(par, veh).compiled is jit.enabled()
    monkeypatch.setenv("PATHBENCH_JIT", "0")
    monkeypatch.setattr(jit, "_BUILT", {})
    slow = run("lane_change", veh, "mpc", 20.0, par, initial_offset=0.5)
    assert TRACKERS.get("mpc")(par, veh).compiled is False
    assert fast.status == slow.status == "ok"
    for col in ("cte", "steer_cmd", "x", "y"):
        assert np.array_equal(fast.trace[col], slow.trace[col])
