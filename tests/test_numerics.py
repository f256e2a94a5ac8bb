"""Results do not depend on the CPU's choice of floating-point kernels (issue 27).

One machine cannot run another CPU, but it can run another kernel: OpenBLAS takes
``OPENBLAS_CORETYPE`` and numba ``NUMBA_CPU_NAME``. These tests show that the kernel
choice is what moved the last digits between machines (another OpenBLAS kernel changes
the dynamic MPC's metrics), that pathbench pins it (the manifest says which ran), that
numba's host-specific code generation changes nothing, and that a run on native kernels
agrees with the pinned one within the README's stated tolerance.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

from pathbench.core import numerics

ROOT = Path(__file__).parent.parent
#: the README's bound: every metric on other kernels agrees with the pinned one to this
#: relative difference (the dynamic MPC's steering rate moves most: over the comparison
#: study's held-out runs on this machine's native kernel and on Katmai, up to ~1.3e-2; its
#: RMS cte up to ~3e-3)
TOLERANCE = 2e-2

#: the cells most sensitive to the last bit: the dynamic MPC (its prediction model is an
#: expm of BLAS products), LQR (a DARE), the EKF on a noisy drive
SCRIPT = """
import json, sys
from pathbench.sim.runspec import RunSpec
from pathbench.sim.loop import simulate
from pathbench.core import numerics
from pathbench.model.courses import build_course
arc = build_course("circle", {"radius": 60, "laps": 0.5}, name="circle_r60")
cells = {
    "mpc_dynamic u_turn 30": dict(course="u_turn", speed_kmh=30, tracker="mpc",
        tracker_params={"model": "dynamic", "w_cte": 35.85, "w_ddelta": 11.21, "w_psi": 1.777}),
    "mpc_dynamic circle_r60 50": dict(course=arc, speed_kmh=50, tracker="mpc",
        tracker_params={"model": "dynamic", "w_cte": 35.85, "w_ddelta": 11.21, "w_psi": 1.777}),
    "lqr u_turn 30": dict(course="u_turn", speed_kmh=30, tracker="lqr",
        tracker_params={"q1": 1.129, "q3": 1.274}),
    "stanley ekf lane_change 35": dict(course="lane_change", speed_kmh=35, tracker="stanley",
        estimator="ekf", seed=1),
}
out = {}
for name, kw in cells.items():
    m = simulate(RunSpec.create(**kw)).metrics
    out[name] = {k: m[k] for k in ("rms_cte", "max_abs_cte", "rms_steer_rate", "rms_heading_err")}
print(json.dumps({"metrics": out, "numerics": numerics.describe()}))
"""

x86 = platform.machine() in ("x86_64", "AMD64")


def _run(**env: str) -> dict:
    keep = {k: v for k, v in os.environ.items()
            if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES",
                         "PATHBENCH_NATIVE_MATH", "NUMBA_CPU_NAME")}  # fmt: skip
    out = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True,
                         env={**keep, **env}, timeout=300, check=True)  # fmt: skip
    return json.loads(out.stdout.splitlines()[-1])


@pytest.fixture(scope="module")
def pinned() -> dict:
    return _run()


def _rel(a: dict, b: dict) -> float:
    """The largest relative difference between two runs' metrics."""
    return max(abs(a[c][k] - b[c][k]) / abs(a[c][k]) for c in a for k in a[c] if a[c][k])


@pytest.mark.skipif(not x86, reason="the pins tested here are x86-64's")
def test_a_run_pins_the_generic_kernels_and_the_manifest_says_so(pinned):
    info = pinned["numerics"]
    assert info["state"] == "pinned"
    assert info["environment"]["OPENBLAS_CORETYPE"] == "Nehalem"
    assert info["openblas_core"] and set(info["openblas_core"].values()) == {"Nehalem"}
    assert info["numpy_dispatch"] == []  # NumPy's baseline loops only


@pytest.mark.skipif(not x86, reason="OpenBLAS's x86-64 kernel names")
def test_the_kernel_moves_the_last_digits_within_the_stated_tolerance(pinned):
    """Regression (issue 27): the dynamic MPC's metrics differed between machines in the 4th
    digit. Another kernel (the generic Katmai, which every x86-64 CPU runs) reproduces
    that on this machine: the metrics move, by less than TOLERANCE."""
    other = _run(PATHBENCH_NATIVE_MATH="1", OPENBLAS_CORETYPE="Katmai")
    assert other["numerics"]["state"] == "native"
    assert set(other["numerics"]["openblas_core"].values()) == {"Katmai"}
    a, b = pinned["metrics"], other["metrics"]
    assert a["mpc_dynamic u_turn 30"] != b["mpc_dynamic u_turn 30"]  # the cause, shown
    assert 0 < _rel(a, b) < TOLERANCE
    native = _run(PATHBENCH_NATIVE_MATH="1")  # this CPU's own choice
    assert _rel(a, native["metrics"]) < TOLERANCE


def test_numbas_host_code_generation_changes_nothing(pinned):
    """The compiled model targets the host CPU; without fast-math it rounds as the generic
    target does: bit for bit."""
    generic = _run(NUMBA_CPU_NAME="generic")
    assert generic["metrics"] == pinned["metrics"]
    assert all(math.isfinite(v) for c in generic["metrics"].values() for v in c.values())


def test_a_user_setting_wins_and_is_reported():
    code = "import pathbench, os; from pathbench import numerics; print(numerics.pin())"
    env = {**os.environ, "OPENBLAS_CORETYPE": "Katmai"}
    env.pop("PATHBENCH_NATIVE_MATH", None)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=60, check=True).stdout.strip()  # fmt: skip
    if x86:
        assert out == "set by the user: OPENBLAS_CORETYPE=Katmai"
    late = "import numpy, pathbench; from pathbench import numerics; print(numerics.pin())"
    env.pop("OPENBLAS_CORETYPE")
    out = subprocess.run([sys.executable, "-c", late], capture_output=True, text=True,
                         env=env, timeout=60, check=True).stdout.strip()  # fmt: skip
    if x86:
        assert out == "numpy imported first"


def test_the_readme_states_the_tested_tolerance():
    readme = (ROOT / "docs" / "getting-started.md").read_text(encoding="utf-8")
    section = readme[readme.index("## Reproducibility") :]
    section = section[: section.index("\n## ", 3)]
    assert f"{TOLERANCE:.0e}".replace("e-0", "e-") in section  # "2e-2"
    assert "OPENBLAS_CORETYPE" in section and "PATHBENCH_NATIVE_MATH" in section
    assert "constraints.txt" in section


def test_describe_names_the_cpu_and_the_versions():
    info = numerics.describe()
    assert info["cpu"] and info["machine"] == platform.machine()
    assert info["numpy"].count(".") >= 1
