"""The MPC's compiled pieces against independent references: the Goldfarb–Idnani QP against
qpOASES (shipped with CasADi) and its own KKT conditions; the hand-derived sensitivities of
the kinematic and dynamic predictions against CasADi's automatic derivatives of the same
residuals (mpc_problem's NLP)."""

from __future__ import annotations

import numpy as np
import pytest

from pathbench.control.trackers import mpc_kernel, mpc_qp
from pathbench.control.trackers.mpc_problem import n_params, problem

N = 12


def _problem(rng: np.random.Generator, n: int = N):
    m = rng.normal(size=(3 * n, n))
    g = m.T @ m + 0.1 * np.eye(n)
    a = rng.normal(size=n) * rng.choice([0.1, 1.0, 10.0, 100.0])
    lo, hi = -rng.uniform(0.01, 1, n), rng.uniform(0.01, 1, n)
    rlo, rhi = -rng.uniform(0.001, 0.2, n), rng.uniform(0.001, 0.2, n)
    return g, a, lo, hi, rlo, rhi


def _solve(fn, *prob):
    n = prob[1].size
    x, lam_x, lam_a = np.zeros(n), np.zeros(n), np.zeros(n)
    status = fn(*prob, x, lam_x, lam_a)
    return status, x, lam_x, lam_a


def test_the_qp_matches_qpoases_and_its_kkt_conditions():
    import casadi as ca

    rng = np.random.default_rng(1)
    solve = mpc_kernel.compiled()[0]
    diff = np.eye(N) - np.eye(N, k=-1)
    ref = ca.conic("ref", "qpoases", {"h": ca.Sparsity.dense(N, N), "a": ca.DM(diff).sparsity()},
                   {"printLevel": "none"})  # fmt: skip
    actives = []
    for _ in range(60):
        g, a, lo, hi, rlo, rhi = prob = _problem(rng)
        status, x, lam_x, lam_a = _solve(solve, *prob)
        assert status == mpc_qp.OK
        want = np.asarray(ref(h=g, g=a, a=diff, lbx=lo, ubx=hi, lba=rlo, uba=rhi)["x"]).ravel()
        np.testing.assert_allclose(x, want, atol=1e-9)
        # stationarity, feasibility, complementarity, multiplier signs (CasADi's convention)
        np.testing.assert_allclose(g @ x + a + lam_x + diff.T @ lam_a, 0.0, atol=1e-9)
        dx = diff @ x
        assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12)
        assert np.all(dx >= rlo - 1e-12) and np.all(dx <= rhi + 1e-12)
        assert np.all((lam_x >= 0) | np.isclose(x, lo))
        assert np.all((lam_x <= 0) | np.isclose(x, hi))
        assert np.all((lam_a >= 0) | np.isclose(dx, rlo))
        assert np.all((lam_a <= 0) | np.isclose(dx, rhi))
        actives.append(np.count_nonzero(lam_x) + np.count_nonzero(lam_a))
    assert max(actives) >= 5 and min(actives) == 0  # the test reaches both ends


def test_the_compiled_qp_is_its_python_source_bit_for_bit():
    rng = np.random.default_rng(2)
    solve = mpc_kernel.compiled()[0]
    for _ in range(5):
        prob = _problem(rng)
        got = _solve(solve, *prob)
        want = _solve(mpc_qp.solve, *prob)
        assert got[0] == want[0]
        for u, v in zip(got[1:], want[1:], strict=True):
            assert np.array_equal(u, v)


def test_the_qp_reports_infeasible_and_indefinite_problems():
    rng = np.random.default_rng(3)
    g, a, lo, hi, rlo, rhi = _problem(rng)
    assert _solve(mpc_qp.solve, g, a, hi, lo, rlo, rhi)[0] == mpc_qp.INFEASIBLE  # lo > hi
    g_bad = g.copy()
    g_bad[0, 0] = -1.0
    assert _solve(mpc_qp.solve, g_bad, a, lo, hi, rlo, rhi)[0] == mpc_qp.INDEFINITE


def _params(model: str, rng: np.random.Generator, n: int) -> np.ndarray:
    p = np.zeros(n_params(model, n))
    p[:4] = (0.3, 0.05, 0.01, 9.0)  # e_y, e_psi, u_prev, v
    p[4:8] = np.sqrt((10.0, 5.0, 0.1, 50.0))
    p[8] = 0.02  # the measured angle
    if model == "kinematic":
        p[9:14] = (1.3, 2.4, 0.05, np.exp(-0.05 / 0.1), np.exp(-0.025 / 0.1))
        p[14:] = rng.uniform(-0.05, 0.05, n)
    else:
        p[9:11] = (0.1, -0.02)
        p[11:36] = (np.eye(5) + 0.05 * rng.normal(size=(5, 5))).ravel(order="F")
        p[36:41] = rng.normal(size=5) * 0.1
        p[41:46] = rng.normal(size=5) * 0.1
        p[46:] = rng.uniform(-0.05, 0.05, n)
    return p


@pytest.mark.parametrize("model", ["kinematic", "dynamic"])
def test_the_sensitivities_and_condensed_qp_are_casadis_derivatives(model):
    import casadi as ca

    rng = np.random.default_rng(4)
    nlp = problem(model, N)
    jr = ca.Function("jr", [nlp["x"], nlp["p"]], [ca.jacobian(nlp["r"], nlp["x"]), nlp["r"]])
    roll = mpc_kernel._kinematic if model == "kinematic" else mpc_kernel._dynamic
    for _ in range(3):
        p = _params(model, rng, N)
        u = rng.uniform(-0.2, 0.2, N)
        jac, r = (np.asarray(v) for v in jr(u, p))
        r = r.ravel()
        ey, ep, jy, jp = np.empty(N), np.empty(N), np.zeros((N, N)), np.zeros((N, N))
        roll(u, p, ey, ep, jy, jp)
        np.testing.assert_allclose(p[4] * ey, r[0::4], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(p[5] * ep, r[1::4], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(p[4] * jy, jac[0::4], rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(p[5] * jp, jac[1::4], rtol=1e-10, atol=1e-13)
        hh, gg = np.empty((N, N)), np.empty(N)
        mpc_kernel._condense(u, p, ey, ep, jy, jp, hh, gg)
        np.testing.assert_allclose(hh, 2 * jac.T @ jac, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(gg, 2 * jac.T @ r, rtol=1e-10, atol=1e-12)
