"""LQR: the gain against an independent Riccati solution, stability, feed-forward."""

from __future__ import annotations

import numpy as np
import pytest

from pathbench.control.trackers import TRACKERS
from pathbench.control.trackers.lqr import discrete_gain, error_model
from pathbench.core.errors import ConfigError
from pathbench.model.vehicle.params import VEHICLES
from tests.conftest import run


def riccati_iteration(ad, bd, q, r, iters=200_000, tol=1e-13):
    """Iterate the Riccati difference equation P ← Q + AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA."""
    p = q.copy()
    for _ in range(iters):
        bpb = r + bd.T @ p @ bd
        k = np.linalg.solve(bpb, bd.T @ p @ ad)
        p_next = q + ad.T @ p @ ad - ad.T @ p @ bd @ k
        if np.max(np.abs(p_next - p)) < tol * max(1.0, np.max(np.abs(p))):
            p = p_next
            break
        p = p_next
    return np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad)


@pytest.mark.parametrize("kmh", [10.0, 20.0, 35.0])
@pytest.mark.parametrize("q", [(1, 0, 0, 0), (10, 1, 5, 0.5)])
def test_gain_equals_riccati_iteration_and_is_stable(kmh, q):
    veh = VEHICLES.get("e2o")
    qm = np.diag(q).astype(float)
    k, ad, bd = discrete_gain(veh, kmh / 3.6, 0.02, qm, 10.0)
    k_iter = riccati_iteration(ad, bd, qm, np.array([[10.0]]))
    np.testing.assert_allclose(k, k_iter, rtol=1e-6, atol=1e-9)
    assert np.max(np.abs(np.linalg.eigvals(ad - bd @ k))) < 1.0


def test_error_model_entries_by_hand():
    """Rajamani eq. 2.45 with 2Cα = c (per axle); B's last entry is lf cf / Iz."""
    veh = VEHICLES.get("e2o")
    v = 8.0
    a, b = error_model(veh, v)
    m, iz, lf, lr, cf, cr = veh.mass, veh.iz, veh.lf, veh.lr, veh.cf, veh.cr
    assert b[3, 0] == pytest.approx(lf * cf / iz)
    assert b[1, 0] == pytest.approx(cf / m)
    assert a[1, 1] == pytest.approx(-(cf + cr) / (m * v))
    assert a[3, 2] == pytest.approx((cf * lf - cr * lr) / iz)
    assert a[3, 3] == pytest.approx(-(cf * lf**2 + cr * lr**2) / (iz * v))


def test_gain_is_scheduled_by_speed():
    veh = VEHICLES.get("e2o")
    trk = TRACKERS.get("lqr")({}, veh, 0.02)
    g10, g35 = trk.gain(10 / 3.6), trk.gain(35 / 3.6)
    assert g10 != g35
    k35, _, _ = discrete_gain(veh, round(35 / 3.6 / 0.25) * 0.25, 0.02,
                              np.diag([1.0, 0, 0, 0]), 10.0)  # fmt: skip
    np.testing.assert_allclose(g35, k35.ravel(), rtol=1e-12)


def test_feedforward_removes_steady_state_error():
    """20 m circle at 35 km/h, dynamic model: < 0.02 m with feed-forward (linear tyres),
    clearly more without it, < 0.05 m with the Fiala tyre and the default actuators."""
    e2o = VEHICLES.get("e2o")
    lin = e2o.replace(tire="linear")
    with_ff = run("circle", lin, "lqr", 35.0)
    without = run("circle", lin, "lqr", 35.0, {"feedforward": False})
    fiala = run("circle", e2o, "lqr", 35.0)
    assert with_ff.status == without.status == fiala.status == "ok"
    assert abs(with_ff.metrics["ss_cte"]) < 0.02
    assert abs(without.metrics["ss_cte"]) > 0.1
    assert abs(without.metrics["ss_cte"]) > 10 * abs(with_ff.metrics["ss_cte"])
    assert abs(fiala.metrics["ss_cte"]) < 0.05


def test_bad_parameters():
    veh = VEHICLES.get("e2o")
    with pytest.raises(ConfigError, match=r"trackers\.lqr\.q1: must be >= 0"):
        TRACKERS.get("lqr")({"q1": -1}, veh)
    with pytest.raises(ConfigError, match=r"trackers\.lqr\.r: must be > 0"):
        TRACKERS.get("lqr")({"r": 0}, veh)
    with pytest.raises(ConfigError, match=r"trackers\.lqr\.q5: unknown parameter"):
        TRACKERS.get("lqr")({"q5": 1}, veh)


def test_q1_zero_refused():
    with pytest.raises(ConfigError, match=r"trackers\.lqr\.q1: must be > 0"):
        TRACKERS.get("lqr")({"q1": 0}, VEHICLES.get("e2o"))
