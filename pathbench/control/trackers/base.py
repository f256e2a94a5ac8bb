"""What every lateral tracker is and sees.

A tracker is a class registered in :data:`TRACKERS` with a nested frozen
dataclass ``Params`` (its gains, with defaults), constructed as
``Tracker(params, vehicle)``. The simulator calls :meth:`Tracker.reset` once and
then :meth:`Tracker.steer` at the control rate; it returns the road-wheel angle
command [rad], which the simulator saturates at the vehicle's limit.

Trackers see only an :class:`Observation` and the :class:`~pathbench.model.path.Path`;
they know nothing of campaigns, files or the simulator's internals. Each tracker
chooses its own reference point (pure pursuit: rear axle; Stanley: front axle;
PID/LQR: CG) and projects it on the path itself with :meth:`Tracker.project`,
which keeps the search hint between calls.

A **law tracker** (:class:`LawTracker`: the built-in closed-form ones) states its law as one
module-level function of floats and arrays (:data:`LAW_SIGNATURE`), its gains in a float
array ``tp`` and its state in ``ts`` (``ts[0]`` the projection hint, ``ts[1]`` reserved for a
request to Python, 0 if none, in every law). :meth:`LawTracker.steer` calls that function
compiled by numba (:func:`pathbench.core.jit.compile_copy`), and the simulator's compiled loop
(:mod:`pathbench.sim.loop_kernel`) calls the same compiled function: one source for both
loops.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from pathbench.control.observation import Observation
from pathbench.core.config import build
from pathbench.core.registry import Registry
from pathbench.model import path_kernels
from pathbench.model.path import Path, Projection
from pathbench.model.vehicle.params import VehicleParams

#: The projection result a tracker works with.
Reference = Projection

TRACKERS: Registry[type[Tracker]] = Registry("tracker")

__all__ = ["LAW_SIGNATURE", "TRACKERS", "LawTracker", "Observation", "Reference", "Tracker"]

#: the path's kernel arrays a law reads, as numba types: ``(segs, s0, meta, gs, gx, gy, gk)``
PATH_TUPLE = "Tuple((float64[:, ::1], " + ", ".join(["float64[::1]"] * 6) + "))"
#: numba signature of a law: ``law(tp, ts, pk, ob) -> δ_cmd``: gains, state, the path's arrays
#: (:data:`PATH_TUPLE`) and the observation ``ob = [x, y, yaw, vx, vy, yaw rate, measured
#: road-wheel angle]`` (m, rad, m/s, rad/s)
LAW_SIGNATURE = f"float64(float64[::1], float64[::1], {PATH_TUPLE}, float64[::1])"


class Tracker:
    """Base class of lateral trackers.

    Parameters
    ----------
    params
        An instance of the subclass's ``Params`` dataclass (or a mapping, which
        is checked and converted).
    vehicle
        The vehicle the tracker is designed for (its nominal parameters).
    dt
        Control period [s].

    Examples
    --------
    A law of one's own — heading error plus half the cross-track error — run in the closed
    loop on the lane change at 20 km/h from 0.5 m off the path (register it with
    ``@TRACKERS.register("name")`` to use it in campaigns: docs/tutorial.md):

    >>> import dataclasses, math
    >>> import pathbench as pb
    >>> from pathbench.control.speed import SPEED_CONTROLLERS
    >>> from pathbench.control.trackers.base import Tracker
    >>> class HeadingP(Tracker):
    ...     @dataclasses.dataclass(frozen=True)
    ...     class Params:
    ...         k: float = 1.0  # [1/s]
    ...     def steer(self, obs, path):
    ...         ref = self.project(obs.x, obs.y, path)
    ...         e = math.atan2(math.sin(obs.yaw - ref.heading), math.cos(obs.yaw - ref.heading))
    ...         return -self.params.k * e - 0.5 * ref.cte
    >>> car = pb.load_vehicle("e2o")
    >>> pid = SPEED_CONTROLLERS.get("pid")
    >>> res = pb.closed_loop(pb.load_course("lane_change"), car, HeadingP(HeadingP.Params(), car),
    ...                      pid(pid.Params(), car), 20 / 3.6, pb.SimSettings(initial_offset=0.5))
    >>> res.status, res.metrics["completion"], round(res.metrics["rms_cte"], 3)  # [m]
    ('ok', 1.0, 0.09)
    """

    Params: ClassVar[type]
    registry_name: ClassVar[str] = ""
    #: rough cost of one control step relative to a closed-form law (dispatch order only)
    relative_cost: ClassVar[float] = 1.0

    def __init__(self, params: Any, vehicle: VehicleParams, dt: float = 0.02) -> None:
        if not isinstance(params, self.Params):
            params = build(self.Params, params, prefix=f"trackers.{self.registry_name}")
        self.params = params
        self.vehicle = vehicle
        self.dt = dt
        self._hint: float | None = 0.0

    def reset(self) -> None:
        """Forget all state (called before each run).

        The projection hint restarts at ``s = 0``: every run starts at the course's start.
        """
        self._hint = 0.0

    def project(self, x: float, y: float, path: Path) -> Reference:
        """Project a reference point on the path, keeping the search hint."""
        ref = path.project(x, y, self._hint)
        self._hint = ref.s
        return ref

    def steer(self, obs: Observation, path: Path) -> float:
        """Road-wheel angle command [rad] for this control instant."""
        raise NotImplementedError

    def stats(self) -> dict[str, float]:
        """Extra per-run figures for the metrics (e.g. solver fall-backs)."""
        return {}


_LAWS: dict[Callable[..., float], Callable[..., float]] = {}
#: requests a law may make in one control step before it counts as stuck
MAX_REQUESTS = 8


def stuck(tracker: Any) -> RuntimeError:
    """The error of a law that asked :data:`MAX_REQUESTS` times in one step."""
    return RuntimeError(
        f"{type(tracker).__name__}: its law asked {MAX_REQUESTS} times in one step "
        "(serve() does not answer it)"
    )


def compiled_law(cls: type[LawTracker]) -> Callable[..., float]:
    """``cls.law`` compiled in this process (once; from the cache), the path's functions and
    ``cls.law_helpers`` in it compiled too; the Python function when the JIT is off."""
    law = cls.law
    fn = _LAWS.get(law)
    if fn is None:
        kern = path_kernels.compiled()
        if not path_kernels.is_compiled():
            fn = law
        else:
            from pathbench.core import fmath
            from pathbench.core.jit import compile_copy, kernels

            env: dict[str, Any] = dict(kern)
            names = list(fmath.SIGNATURES)
            fns = kernels(*((getattr(fmath, k), fmath.SIGNATURES[k]) for k in names))
            env.update(zip(names, fns, strict=True))
            try:
                for helper, sig in cls.law_helpers:
                    env[helper.__name__] = compile_copy(helper, env, signature=sig)
                fn = compile_copy(law, env, signature=LAW_SIGNATURE)
            except Exception as exc:  # a plugin's law numba cannot compile: run it in Python
                import warnings

                warnings.warn(
                    f"pathbench: {cls.__name__}'s law runs as Python, slower (numba could not "
                    f"compile it: {type(exc).__name__}: {str(exc).splitlines()[0]})",
                    stacklevel=2,
                )
                fn = law
        _LAWS[law] = fn
    return fn


class LawTracker(Tracker):
    """A tracker whose law is one compilable function (see the module's docstring).

    Subclasses set :attr:`law` (a module-level function with :data:`LAW_SIGNATURE`; the
    path's arrays and the observation are unpacked at its head),
    :attr:`law_state` (the length of ``ts``, at least 2) and :meth:`law_params`; they may
    serve requests (:meth:`serve`). A subclass that overrides :meth:`steer` is run by the
    Python loop only.
    """

    law: ClassVar[Callable[..., float]]
    law_state: ClassVar[int] = 2
    #: whether the law may ask Python for something (``ts[1]``; :meth:`serve`)
    requests: ClassVar[bool] = False
    #: module-level functions the law calls, with their numba signatures
    law_helpers: ClassVar[tuple[tuple[Callable[..., Any], str], ...]] = ()

    def __init__(self, params: Any, vehicle: VehicleParams, dt: float = 0.02) -> None:
        super().__init__(params, vehicle, dt)
        if self.law_state < 2:
            raise TypeError(
                f"{type(self).__name__}.law_state must be >= 2 (ts[0] is the "
                "projection hint, ts[1] the request slot)"
            )
        self.tp = np.ascontiguousarray(self.law_params(), dtype=float)
        self.ts = np.zeros(self.law_state)
        self._ob = np.zeros(7)

    def law_params(self) -> np.ndarray:
        """The law's gains and constants, ``tp``."""
        raise NotImplementedError

    def reset(self) -> None:
        super().reset()
        self.ts[:] = 0.0

    def serve(self, asked: np.ndarray) -> None:
        """Answer the law's request (``asked``: its state when it asked, ``asked[1] != 0``)
        by changing ``tp``; the step is then made again from the state before it."""
        raise RuntimeError(f"{type(self).__name__}: unexpected request {asked[1]}")

    def steer(self, obs: Observation, path: Path) -> float:
        law = type(self).law
        fn = _LAWS.get(law) or compiled_law(type(self))
        pk = path.python_arrays() if fn is law else path.kernel_arrays()
        ob = self._ob
        ob[0], ob[1], ob[2], ob[3] = obs.x, obs.y, obs.yaw, obs.vx
        ob[4], ob[5], ob[6] = obs.vy, obs.yaw_rate, obs.steer
        ts = self.ts
        if not self.requests:
            return fn(self.tp, ts, pk, ob)
        for _ in range(MAX_REQUESTS):
            saved = ts.copy()
            d = fn(self.tp, ts, pk, ob)
            if ts[1] == 0.0:
                return d
            asked = ts.copy()
            ts[:] = saved  # the step is made again once the request is served
            self.serve(asked)
        raise stuck(self)
