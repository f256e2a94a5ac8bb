"""Compiled CasADi Functions: the same numbers as interpreted, a per-user cache that two
processes can fill at once, and a fall-back with one notice when there is no compiler."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from pathbench.core import codegen

ROOT = Path(__file__).resolve().parent.parent
needs_cc = pytest.mark.skipif(codegen.compiler() is None, reason="no C compiler")


def _function(name: str = "pb_test_fn"):
    import casadi as ca

    x = ca.SX.sym("x", 3)
    p = ca.SX.sym("p", 2)
    y = ca.vertcat(ca.sin(x[0]) * p[0] + x[1] ** 2, ca.exp(-x[2]) * p[1], ca.atan2(x[0], p[0]))
    return ca.Function(name, [x, p], [y], ["x", "p"], ["y"])


@pytest.fixture()
def fresh(monkeypatch, tmp_path):
    """An empty cache and a process that has printed no notice yet."""
    monkeypatch.setenv("PATHBENCH_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("PATHBENCH_COMPILE", raising=False)
    monkeypatch.setattr(codegen, "_LOADED", {})
    monkeypatch.setitem(codegen._state, "noticed", False)
    monkeypatch.setitem(codegen._state, "quiet", False)
    monkeypatch.setitem(codegen._state, "failed", "")
    return tmp_path / "cache"


@needs_cc
def test_compiled_equals_interpreted_and_is_cached(fresh, monkeypatch):
    fn = _function()
    ext = codegen.compiled(fn)
    assert ext is not fn and ext.is_a("External")
    libs = list(fresh.glob("pb_test_fn-*.so"))
    assert len(libs) == 1 and not list(fresh.glob("*.part"))
    rng = np.random.default_rng(0)
    for _ in range(20):
        x, p = rng.normal(size=3), rng.normal(size=2)
        np.testing.assert_allclose(np.asarray(ext(x, p)).ravel(), np.asarray(fn(x, p)).ravel(),
                                   rtol=1e-14, atol=1e-15)  # fmt: skip
    # a second process-level request loads the cached library without compiling
    monkeypatch.setattr(codegen, "_LOADED", {})

    def no_compiler(*a, **k):
        raise AssertionError("compiled again")

    monkeypatch.setattr(subprocess, "run", no_compiler)
    assert codegen.compiled(_function()).is_a("External")


@needs_cc
def test_two_processes_compiling_at_once_both_succeed(fresh):
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT)!r})
        sys.path.insert(0, {str(ROOT / "tests")!r})
        from test_codegen import _function
        from pathbench.core import codegen
        f = codegen.compiled(_function("pb_race_fn"))
        print(f.is_a("External"), float(f([0.3, 0.2, 0.1], [1.0, 2.0])[0]))
    """)
    env = {**os.environ, "PATHBENCH_CACHE": str(fresh)}
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]  # fmt: skip
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    assert [o[0].split()[0] for o in outs] == ["True", "True"]
    assert outs[0][0] == outs[1][0]
    assert len(list(fresh.glob("pb_race_fn-*.so"))) == 1
    assert not list(fresh.glob("*.part"))


def test_no_compiler_falls_back_with_one_notice(fresh, monkeypatch, capsys):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    fn = _function()
    assert codegen.compiled(fn) is fn
    assert codegen.compiled(_function("pb_other")).is_a("SXFunction")
    err = capsys.readouterr().err
    assert err.count("no C compiler found") == 1
    assert "interpreted" in err and "PATHBENCH_COMPILE=0" in err
    assert "no C compiler" in codegen.last_failure()


def test_failed_compilation_falls_back(fresh, monkeypatch, capsys):
    monkeypatch.setenv("CC", "false")  # a "compiler" that always fails
    fn = _function()
    assert codegen.compiled(fn) is fn
    assert "compiling pb_test_fn failed" in capsys.readouterr().err
    assert not list(fresh.glob("*.part"))  # nothing half-written is left


def test_turned_off_quietly(fresh, monkeypatch, capsys):
    monkeypatch.setenv("PATHBENCH_COMPILE", "0")
    fn = _function()
    assert codegen.compiled(fn) is fn
    assert capsys.readouterr().err == ""
    assert not fresh.exists()


def test_workers_stay_quiet(fresh, monkeypatch, capsys):
    monkeypatch.setenv("CC", "/nonexistent/cc")
    codegen.quiet()
    codegen.compiled(_function())
    assert capsys.readouterr().err == ""


def test_lenient_qp_refuses_code_it_does_not_know():
    with pytest.raises(ValueError, match="no QP status block"):
        codegen.lenient_qp("int main(void) { return 0; }")


def test_bound_checks_its_arrays():
    fn = _function()
    with pytest.raises(ValueError, match="input 0 needs 3"):
        codegen.BufferedCall(fn, [np.zeros(2), np.zeros(2)])
    b = codegen.BufferedCall(fn)
    b.args[0][:] = (0.3, 0.2, 0.1)
    b.args[1][:] = (1.0, 2.0)
    assert b() == 0
    np.testing.assert_allclose(b.out[0], np.asarray(fn([0.3, 0.2, 0.1], [1.0, 2.0])).ravel())


def test_campaign_without_compiler_prints_one_notice(tmp_path):
    """Eight MPC jobs (both models) with CasADi's qrqp step on two worker processes, no
    compiler: every job runs (interpreted) and the notice appears once, from the parent.
    (The default step, numba's, needs no C compiler.)"""
    camp = tmp_path / "c.yaml"
    camp.write_text(
        textwrap.dedent("""
        name: nocc
        courses: [straight, lane_change]
        speeds_kmh: [10, 20]
        trackers:
          mpc: {model: [kinematic, dynamic], solver: qrqp}
    """)
    )
    env = {**os.environ, "CC": "/nonexistent/cc", "PATHBENCH_CACHE": str(tmp_path / "cache")}
    env.pop("PATHBENCH_COMPILE", None)
    done = subprocess.run([sys.executable, "-m", "pathbench", "run", str(camp), "--out",
                           str(tmp_path / "out"), "-j", "2"], env=env, capture_output=True,
                          text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr
    text = done.stdout + done.stderr
    assert text.count("no C compiler found") == 1, text
    import pandas as pd

    df = pd.read_parquet(tmp_path / "out" / "metrics.parquet")
    assert len(df) == 8 and set(df["status"]) == {"ok"}
    assert set(df["tracker.model"]) == {"kinematic", "dynamic"}


@needs_cc
def test_a_patch_that_does_not_apply_falls_back(fresh, capsys):
    """Generated code the patch does not recognise (another CasADi): interpreted, one notice,
    never a crash of the tracker."""
    fn = _function()
    assert codegen.compiled(fn, codegen.lenient_qp) is fn
    assert "not compiling pb_test_fn (lenient_qp: no QP status block" in capsys.readouterr().err
