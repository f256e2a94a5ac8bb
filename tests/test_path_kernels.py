"""The path's compiled kernels are their Python source bit for bit on every shipped course (the
Python run on the path's lists, the compiled on its arrays), and the MPC's curvature preview
is numpy's linear interpolation (but at the seam of a closed path, where numpy's periodic
form mixes the lap's last sample into its first 0.25 m)."""

from __future__ import annotations

import numpy as np
import pytest

import pathbench as pb
from pathbench.model import path_kernels as pk

COURSES = ["straight", "lane_change", "circle", "sinusoid", "figure_eight", "u_turn", "loop",
           "road_3km"]  # fmt: skip


@pytest.mark.parametrize("name", COURSES)
def test_compiled_projection_and_evaluation_are_the_python_source(name):
    path = pb.load_course(name).path
    fast = pk.compiled()
    assert pk.is_compiled() or not pb.core.jit.enabled()
    rng = np.random.default_rng(7)
    s = rng.uniform(-20.0, path.length + 20.0, 300)
    lateral = rng.normal(0.0, 3.0, 300)
    lateral[::10] *= 20  # far off the path: the hint is lost, the whole path is searched
    for si, li in zip(s, lateral, strict=True):
        x, y = path.position(float(np.clip(si, 0, path.length)), float(li))
        for hint, has in ((float(si) + 3.0, True), (0.0, False)):
            want = pk.project(path._seg, path._s0, path._meta_t, path._gs, path._gx, path._gy,
                              x, y, hint, has)  # fmt: skip
            got = fast["project"](path._segs, path._s0a, path._meta, path._gs, path._gx,
                                  path._gy, x, y, hint, has)  # fmt: skip
            assert got == want
        want = pk.evaluate(path._seg, path._s0, path._meta_t, float(si))
        assert fast["evaluate"](path._segs, path._s0a, path._meta, float(si)) == want
    for s_at in np.linspace(1.0, path.length - 1.0, 25):  # a point on a normal projects back
        ref = path.project(*path.position(float(s_at), 0.4), float(s_at) - 1.0)
        assert (ref.s, ref.cte) == pytest.approx((s_at, 0.4), abs=1e-6)


@pytest.mark.parametrize("name", ["sinusoid", "u_turn", "loop", "circle"])
def test_the_curvature_preview_is_linear_interpolation(name):
    path = pb.load_course(name).path
    s = np.linspace(-10.0, path.length + 10.0, 2001)
    got = path.curvature_preview(s)
    if path.closed:
        # numpy's periodic form mixes the lap's first and last sample (both at s = 0 after the
        # modulo) over the first and last 0.25 m; away from the seam it is the same
        want = np.interp(s, path._gs, path._gk, period=path.lap_length)
        q = s % path.lap_length
        away = (q > 0.3) & (q < path.lap_length - 0.3)
        np.testing.assert_allclose(got[away], want[away], rtol=0, atol=1e-12)
        # at the seam each side keeps its own sample: the end of the lap, then its start
        gs, gk = path._gs, path._gk
        assert path.curvature_preview(np.array([0.1]))[0] == pytest.approx(
            gk[0] + 0.4 * (gk[1] - gk[0]), abs=1e-12
        )
        end = path.lap_length - 0.1
        w = (end - gs[-2]) / (gs[-1] - gs[-2])
        assert path.curvature_preview(np.array([end]))[0] == pytest.approx(
            gk[-2] + w * (gk[-1] - gk[-2]), abs=1e-12
        )
    else:
        want = np.interp(s, path._gs, path._gk, left=0.0, right=0.0)
        assert np.array_equal(got, want)
    out = np.empty(20)
    pk.compiled()["preview"](path._gs, path._gk, path._meta, 12.0, 0.5, out)
    np.testing.assert_array_equal(out, path.curvature_preview(12.0 + 0.5 * (np.arange(20) + 0.5)))
