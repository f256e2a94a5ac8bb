"""The closed loop compiled: one run of a built-in law tracker with the PID speed controller,
as machine code, the same trace bit for bit as :func:`pathbench.sim.loop.closed_loop`.

:func:`run` is the Python loop's step sequence for the runs it covers (see
:func:`supported`): true state, no sensor noise, no EKF, no road disturbances, pathbench's
bicycle model (any plant parameters), a constant reference speed or the curvature profile's
table by distance, a :class:`~pathbench.control.trackers.base.LawTracker` (built in, or a
plugin's whose law compiles) and the ``pid`` speed controller. It calls the functions the
Python loop's parts call — the tracker's law,
:func:`~pathbench.control.speed.pid.pid_speed_law`, the actuators'
:func:`~pathbench.model.vehicle.actuators.steer_advance` and ``pt_advance``, the model's RK4
step, the path's projection and CPython's ``hypot`` (:mod:`pathbench.core.fmath`) — compiled,
so both loops compute the same floats in the same order; ``tests/test_loop_kernel.py`` runs
every built-in law tracker on every shipped course both ways and compares the traces bit for
bit. ``ctrl_ms`` is the law's wall time read from the same monotonic clock.

:func:`compiled` compiles :func:`run` once per (tracker, speed controller) pair and process
(:func:`pathbench.core.jit.compile_copy`, cached per user). All the loop's state lives in the
array ``st``: when the law asks Python for something (LQR: a speed band's gain), :func:`run`
returns :data:`REQUEST` with the state as it was before that control step, the tracker serves
the request (its Python time is added to that step's ``ctrl_ms``, as the Python loop times
it) and :func:`run` is called again; so too when the trace rows are full (:data:`FULL`: the
array doubles). Everything else — trackers that override ``steer``, the MPC, the adaptive PID,
noise, the EKF, road disturbances, CommonRoad's plants, speed profiles in time — and
``PATHBENCH_JIT=0`` run the Python loop.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from pathbench.control.speed.profiles import table_speed
from pathbench.control.trackers.base import MAX_REQUESTS, stuck
from pathbench.core.fmath import hypot
from pathbench.model.path_kernels import project, wrap

# run's return codes (the status of the run, or a request to Python)
TIMEOUT, END, DURATION, DIVERGED, NONFINITE, BAD_STEER, REQUEST, FULL = range(8)
#: trace rows allocated at first (then doubled when full: FULL)
FIRST_ROWS = 4096
#: the layout of ``st`` (then, from index 16, the law's state when it asked)
STATE = (
    "k",
    "x",
    "y",
    "yaw",
    "vx",
    "vy",
    "r",
    "s_hint",
    "dist",
    "u",
    "fx",
    "rows",
    "status",
    "info_a",
    "info_b",
    "spare",
)
N_STATE = 16
#: the layout of ``cfg``
CONFIG = (
    "dt",
    "n_ctrl",
    "dt_ctrl",
    "max_steer",
    "length",
    "div",
    "duration",
    "max_steps",
    "v_ref",
    "by_distance",
    "table_step",
)


def _bound_when_compiled(*args: Any) -> Any:
    """The names :func:`run` calls that :func:`compiled` binds (``compile_copy``'s ``env``):
    the tracker's law, the speed law, the clock, the actuators and the model, compiled."""
    raise RuntimeError("run is only run compiled (loop_kernel.compiled)")


tracker_law = speed_law = now_ns = _bound_when_compiled
steer_command = steer_advance = pt_advance = model_step = lat_accel = _bound_when_compiled


# run is long on purpose: it is closed_loop's flat hot loop, step for step.
def run(
    mp: np.ndarray,
    sa: np.ndarray,
    pa: np.ndarray,
    tp: np.ndarray,
    ts: np.ndarray,
    sp: np.ndarray,
    ss: np.ndarray,
    segs: np.ndarray,
    s0: np.ndarray,
    meta: np.ndarray,
    gs: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    gk: np.ndarray,
    cfg: np.ndarray,
    vs: np.ndarray,
    vv: np.ndarray,
    st: np.ndarray,
    rows: np.ndarray,
) -> int:
    """Run (or resume) the loop from ``st``; its status code (or :data:`REQUEST`).

    ``mp`` the model's constants, ``sa``/``pa`` the actuators' states, ``tp``/``ts`` the law's
    gains and state, ``sp``/``ss`` the speed controller's, the path's kernel arrays,
    ``cfg`` (:data:`CONFIG`), the speed table ``vs, vv`` of a profile by distance (used when
    ``cfg[9]`` is 1; else the constant ``cfg[8]``), ``st`` (:data:`STATE`) and ``rows``, one
    trace row per control step in :data:`pathbench.sim.trace.COLUMNS` order.
    """
    dt = cfg[0]
    n_ctrl = int(cfg[1])
    dt_ctrl = cfg[2]
    max_steer = cfg[3]
    length = cfg[4]
    div = cfg[5]
    duration = cfg[6]
    max_steps = int(cfg[7])
    vr = cfg[8]
    by_s = cfg[9] != 0.0
    vh = cfg[10]
    k = int(st[0])
    x, y, yaw, vx, vy, r = st[1], st[2], st[3], st[4], st[5], st[6]
    s_hint, dist, u, fx = st[7], st[8], st[9], st[10]
    n = int(st[11])
    nts = ts.shape[0]
    saved = np.empty(nts)
    pk = (segs, s0, meta, gs, gx, gy, gk)
    ob = np.empty(7)
    status = TIMEOUT
    delta = 0.0
    ddelta = 0.0
    while k <= max_steps:
        if k % n_ctrl == 0:
            if n == rows.shape[0]:  # no row left: Python grows the array, then resumes here
                status = FULL
                break
            t = k * dt
            if not (
                math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw) and math.isfinite(vy)
            ):
                status = NONFINITE
                st[13] = t
                break
            ps, cte, heading, kappa, _, _ = project(segs, s0, meta, gs, gx, gy, x, y, s_hint, True)
            if abs(cte) > div:
                status = DIVERGED
                st[13] = cte
                st[14] = ps
                break
            if ps >= length:
                status = END
                break
            if t >= duration:
                status = DURATION
                break
            ob[0], ob[1], ob[2], ob[3], ob[4], ob[5] = x, y, yaw, vx, vy, r
            ob[6] = sa[7]  # the measured angle, before this period's command
            for i in range(nts):
                saved[i] = ts[i]
            c0 = now_ns()
            d_cmd = tracker_law(tp, ts, pk, ob)
            c1 = now_ns()
            if ts[1] != 0.0:  # the law asks Python: come back to this step afterwards
                for i in range(nts):
                    st[N_STATE + i] = ts[i]
                    ts[i] = saved[i]
                status = REQUEST
                break
            s_hint = ps
            if by_s:
                vr = table_speed(vs, vv, vh, ps)
            if d_cmd > max_steer:
                d_cmd = max_steer
            elif d_cmd < -max_steer:
                d_cmd = -max_steer
            elif d_cmd != d_cmd:
                status = BAD_STEER
                st[13] = t
                break
            u = speed_law(sp, ss, vr, vx, dt_ctrl)
            steer_command(sa, d_cmd)
            delta, ddelta = steer_advance(sa)
            row = rows[n]
            row[0] = t
            row[1] = ps
            row[2] = dist
            row[3] = x
            row[4] = y
            row[5] = yaw
            row[6] = hypot(vx, vy)
            row[7] = vx
            row[8] = vy
            row[9] = r
            row[10] = vr
            row[11] = cte
            row[12] = wrap(yaw - heading)
            row[13] = kappa
            row[14] = d_cmd
            row[15] = delta
            row[16] = u
            row[17] = lat_accel(mp, vx, vy, r, delta, 0.0, fx)
            row[18] = (c1 - c0) * 1e-6 + st[15]  # with the Python time of its requests
            st[15] = 0.0
            row[19] = hypot(x - x, y - y)
            row[20] = wrap(yaw - yaw)
            n += 1
        else:
            delta, ddelta = steer_advance(sa)
        fx = pt_advance(pa, u, vx)
        xn, yn, yaw, vx, vy, r = model_step(mp, x, y, yaw, vx, vy, r, delta, ddelta, fx, dt)
        ds = hypot(xn - x, yn - y)
        dist += ds
        x, y = xn, yn
        k += 1
    # on a request (or a full trace) this is the state before the control step
    st[0] = k
    st[1], st[2], st[3], st[4], st[5], st[6] = x, y, yaw, vx, vy, r
    st[7], st[8], st[9], st[10] = s_hint, dist, u, fx
    st[11] = n
    st[12] = status
    return status


_V = "float64[::1]"
_M = "float64[:, ::1]"
RUN_SIGNATURE = f"int64({', '.join([_V] * 7)}, {_M}, {', '.join([_V] * 10)}, {_M})"
_BUILT: dict[tuple[type, type], Callable[..., int]] = {}


def supported(tracker: Any, speed: Any, v_ref: Any, *, plain: bool) -> bool:
    """Whether :func:`run` covers this run: a law tracker (built in, or a plugin's) whose
    ``steer`` is the law's and whose law compiled, the ``pid`` speed controller, a constant
    reference speed or the curvature profile's table by distance, and a ``plain`` run (true
    state, no noise, no road, pathbench's model); and the JIT on."""
    from pathbench.control.speed.pid import PIDSpeed
    from pathbench.control.trackers.base import LawTracker
    from pathbench.model import path_kernels

    if not (
        plain
        and (not callable(v_ref) or _table(v_ref) is not None)
        and isinstance(tracker, LawTracker)
        and type(tracker).steer is LawTracker.steer
        and "steer" not in vars(tracker)  # no steer set on the instance either
        and type(speed) is PIDSpeed
        and "command" not in vars(speed)
    ):
        return False
    from pathbench.control.trackers.base import compiled_law

    path_kernels.compiled()  # compiles them if the JIT is on
    if not path_kernels.is_compiled() or compiled_law(type(tracker)) is type(tracker).law:
        return False
    compiled(type(tracker), type(speed))  # loaded here, before the run's clock starts
    return True


def _table(v_ref: Any) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The speed table of a profile by distance (None for any other function, a wrapper of
    one included)."""
    by_s = callable(v_ref) and getattr(v_ref, "by_distance", False)
    return v_ref.table if by_s and getattr(v_ref, "table_of", None) is v_ref else None


def speed_table(v_ref: Any) -> tuple[np.ndarray, np.ndarray, float, float, float]:
    """``(vs, vv, table step, by_distance, constant speed)`` for :func:`run`'s arguments."""
    table = _table(v_ref)
    if table is None:
        return np.zeros(1), np.zeros(1), 1.0, 0.0, float(v_ref)
    vs, vv, h = table
    return vs, vv, h, 1.0, math.nan


def compiled(tracker_cls: type, speed_cls: type) -> Callable[..., int]:
    """:func:`run` compiled against ``tracker_cls``'s law and ``speed_cls``'s (once per
    process and pair; loaded from the cache after the first time)."""
    fn = _BUILT.get((tracker_cls, speed_cls))
    if fn is None:
        from pathbench.control.speed import pid
        from pathbench.control.trackers.base import compiled_law
        from pathbench.core import fmath
        from pathbench.core.jit import clock_ns, compile_copy, kernels
        from pathbench.model import path_kernels
        from pathbench.model.vehicle import actuators, models

        env: dict[str, Any] = dict(path_kernels.compiled())
        names = list(actuators.SIGNATURES)
        env.update(
            zip(
                names,
                kernels(*((getattr(actuators, k), actuators.SIGNATURES[k]) for k in names)),
                strict=True,
            )
        )
        env["hypot"] = kernels(*((getattr(fmath, k), v) for k, v in fmath.SIGNATURES.items()))[-1]
        _, _, env["lat_accel"], env["model_step"] = models.compiled()
        (pid_output,) = kernels((pid.pid_output, pid.PID_OUTPUT_SIGNATURE))
        env["speed_law"] = compile_copy(
            pid.pid_speed_law, {"pid_output": pid_output}, signature=pid.SPEED_LAW_SIGNATURE
        )
        env["tracker_law"] = compiled_law(tracker_cls)
        env["now_ns"] = clock_ns()
        from pathbench.control.speed import profiles

        sig = f"float64({_V}, {_V}, float64, float64)"
        env["table_speed"] = compile_copy(profiles.table_speed, {}, signature=sig)
        name = f"run_{tracker_cls.__name__}_{speed_cls.__name__}"
        fn = _BUILT[(tracker_cls, speed_cls)] = compile_copy(
            run, env, signature=RUN_SIGNATURE, name=name
        )
    return fn


def run_loop(
    model: Any,
    steer: Any,
    power: Any,
    tracker: Any,
    speed: Any,
    path: Any,
    cfg: np.ndarray,
    v_ref: Any,
    st: np.ndarray,
) -> tuple[np.ndarray, int]:
    """Run :func:`run` to the end of the run, serving the law's requests; the trace rows and
    the status code."""
    import time

    from pathbench.sim.trace import COLUMNS

    fn = compiled(type(tracker), type(speed))
    rows = np.empty((min(int(cfg[7]) // int(cfg[1]) + 2, FIRST_ROWS), len(COLUMNS)))
    pa = (path._segs, path._s0a, path._meta, path._gs, path._gx, path._gy, path._gk)
    nts = tracker.ts.shape[0]
    vs, vv, *_ = speed_table(v_ref)
    asked_at, asks = -1.0, 0
    while True:
        status = fn(
            model._p,
            steer.state,
            power.state,
            tracker.tp,
            tracker.ts,
            speed.sp,
            speed.ss,
            *pa,
            cfg,
            vs,
            vv,
            st,
            rows,
        )
        if status == FULL:
            grown = np.empty((2 * rows.shape[0], rows.shape[1]))
            grown[: rows.shape[0]] = rows
            rows = grown
            continue
        if status != REQUEST:
            return rows[: int(st[11])].copy(), status
        asks = asks + 1 if st[0] == asked_at else 1
        asked_at = st[0]
        if asks > MAX_REQUESTS:
            raise stuck(tracker)
        t0 = time.perf_counter()
        tracker.serve(st[N_STATE : N_STATE + nts].copy())
        st[15] += (time.perf_counter() - t0) * 1e3  # counted in the step's ctrl_ms
