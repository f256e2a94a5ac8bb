"""The compiled vehicle model computes what its Python source computes, bit for bit."""

from __future__ import annotations

import os
import random
import subprocess
import sys

import numpy as np
import pytest

from pathbench.core import jit
from pathbench.model.vehicle import models
from pathbench.model.vehicle.models import BicycleModel
from pathbench.model.vehicle.params import VEHICLES

PYTHON = (models._rhs, models._deriv, models._lat_accel, models._step)


def _cases(n: int, seed: int) -> list[tuple[float, ...]]:
    """Random states and inputs across every branch: standstill, the kinematic-dynamic
    blend, cruising, braking, tyres in and past saturation."""
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        vx = rng.choice([0.0, rng.uniform(0.0, 0.15), rng.uniform(0.5, 3.0), rng.uniform(3, 45)])
        out.append((
            rng.uniform(-100, 100), rng.uniform(-100, 100), rng.uniform(-7, 7), vx,
            rng.uniform(-3, 3), rng.uniform(-1.5, 1.5), rng.uniform(-0.7, 0.7),
            rng.uniform(-2, 2), rng.uniform(-9000, 6000),
        ))  # fmt: skip
    return out


def test_the_suite_runs_the_compiled_model():
    """CI measures and tests the compiled path (numba is a dependency), not the fallback."""
    assert jit.enabled()
    assert all(c is not p for c, p in zip(models.compiled(), PYTHON, strict=True))


@pytest.mark.parametrize("preset", ["e2o", "bmw320i"])
@pytest.mark.parametrize("tire", ["fiala", "linear"])
@pytest.mark.parametrize("kind", ["dynamic", "kinematic"])
@pytest.mark.parametrize("hold", [False, True])
def test_compiled_functions_equal_their_python_source(preset, tire, kind, hold):
    veh = VEHICLES.get(preset).replace(tire=tire)
    consts = models._constants(veh, kind, hold)
    consts[models._EXT_LONG], consts[models._EXT_LAT] = -150.0, 420.0  # a bump, a side wind
    arr = np.array(consts)
    rhs, deriv, lat, step = models.compiled()
    for i, (x, y, yaw, vx, vy, r, d, dd, fx) in enumerate(_cases(600, 7)):
        dt = 0.01 if i % 2 else 0.002
        assert step(arr, x, y, yaw, vx, vy, r, d, dd, fx, dt) == models._step(
            consts, x, y, yaw, vx, vy, r, d, dd, fx, dt
        )
        assert deriv(arr, x, y, yaw, vx, vy, r, d, dd, fx) == models._deriv(
            consts, x, y, yaw, vx, vy, r, d, dd, fx
        )
        assert lat(arr, vx, vy, r, d, dd, fx) == models._lat_accel(consts, vx, vy, r, d, dd, fx)
        assert rhs(arr, yaw, vx, vy, r, d, dd, fx) == models._rhs(consts, yaw, vx, vy, r, d, dd, fx)


def test_the_model_object_holds_external_forces_and_converts_ints():
    veh = VEHICLES.get("e2o")
    m = BicycleModel(veh)
    still = m.deriv(0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    m.set_external(0.0, 500.0)
    pushed = m.deriv(0, 0, 0, 10, 0, 0, 0, 0, 0)  # ints are taken as floats
    assert pushed[4] - still[4] == pytest.approx(500.0 / veh.mass, rel=1e-12)
    assert m.lateral_accel(10, 0, 0, 0, 0, 0) == pytest.approx(pushed[4], rel=1e-12)


def test_turned_off_it_is_the_python_source_and_the_cache_is_per_user(tmp_path):
    code = "from pathbench.model.vehicle import models; print(models.compiled()[3] is models._step)"
    env = {**os.environ, "PATHBENCH_JIT": "0", "PATHBENCH_CACHE": str(tmp_path)}
    off = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert off.stdout.strip() == "True", off.stderr
    env["PATHBENCH_JIT"] = "1"
    env.pop("NUMBA_CACHE_DIR", None)
    on = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert on.stdout.strip() == "False", on.stderr
    cached = sorted(p.name.split("-")[0] for p in (tmp_path / "numba").rglob("*.nbi"))
    # each named with a hash of what it calls (jit._key)
    assert [c.rsplit("_", 1)[0] for c in cached] == [
        "models._deriv", "models._lat_accel", "models._rhs", "models._step"]  # fmt: skip
    assert all(len(c.rsplit("_", 1)[1]) == 16 for c in cached)


def test_the_cache_key_sees_the_functions_a_kernel_calls():
    """numba's cache does not: two helpers of the same name and signature, other code."""

    def one(x: float) -> float:
        return x + 1.0

    def two(x: float) -> float:
        return x + 2.0

    def caller(x: float) -> float:
        return helper(x)  # noqa: F821

    assert jit._key(caller, {"helper": one}) != jit._key(caller, {"helper": two})
    assert jit._key(caller, {"helper": one}) == jit._key(caller, {"helper": one})


def _not_compilable(x: float) -> float:
    return x + len([object()])  # a Python object: numba's nopython mode refuses it


def test_a_function_numba_cannot_compile_runs_as_python_with_a_warning():
    with pytest.warns(UserWarning, match=r"_not_compilable run as Python, slower \(numba"):
        (fn,) = jit.kernels((_not_compilable, "float64(float64)"))
    assert fn is _not_compilable and fn(1.0) == 2.0
    (again,) = jit.kernels((_not_compilable, "float64(float64)"))  # decided once: no warning
    assert again is _not_compilable
