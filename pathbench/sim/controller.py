"""pathbench's controllers in someone else's loop: a tracker and a speed controller stepped
by a user's own simulator or vehicle.

:class:`Controller` builds the run's controllers exactly as :func:`~pathbench.sim.loop.simulate`
does (from a :class:`~pathbench.sim.runspec.RunSpec`: the same names, parameters and checks)
and does, at each control instant, what the closed loop does between sensing and
actuation: project the observed CG on the course, look up the reference speed (by time, or
by the distance reached for a profile by distance), ask the tracker for the road-wheel
angle (saturated at the car's ``max_steer``) and the speed controller for the throttle.
Driven with the true state at the control period on pathbench's own plant, it gives
``simulate``'s trace bit for bit (``tests/test_controller.py``).

Units and frames (SI throughout):

* ``t`` [s]: time since the start of the run, one ``step`` per control period
  (``Controller.dt``): ``t = k · dt``;
* ``x``, ``y`` [m]: the CG's position in the course's frame (the start is
  ``Controller.path.position(0)``);
* ``yaw`` [rad]: heading of the car's axis, counter-clockwise from +x, not wrapped;
* ``vx``, ``vy`` [m/s]: the CG's velocity in the car's frame, forward and to the left;
* ``yaw_rate`` [rad/s]: counter-clockwise positive;
* ``steer`` [rad]: the measured road-wheel angle, left positive (before this command);
* returned ``steer`` [rad]: the commanded road-wheel angle, left positive, within
  ±``max_steer``;
* returned ``throttle`` [-]: throttle/brake in [−1, 1], +1 the full drive force
  (``max_drive_force``, ``max_drive_power``), −1 the full brake force (``max_brake_force``),
  as pathbench's powertrain maps it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from pathbench.control.observation import Observation
from pathbench.model.path import Path
from pathbench.model.vehicle.actuators import Powertrain, resistance_force
from pathbench.model.vehicle.params import VehicleParams
from pathbench.sim.runspec import RunSpec

#: the fields of an observation given as a mapping
FIELDS = ("t", "x", "y", "yaw", "vx", "vy", "yaw_rate", "steer")


class Controller:
    """A tracker and a speed controller to step from one's own loop.

    Parameters
    ----------
    tracker, vehicle, course, speed_kmh
        As in a campaign: a registered tracker, a vehicle preset or file (or
        :class:`VehicleParams`), a course name or :class:`~pathbench.model.courses.Course`,
        the reference speed [km/h].
    **spec
        Any other keyword of :meth:`RunSpec.create`: ``tracker_params``,
        ``speed_controller``, ``speed_params``, ``sim`` (``control_hz`` sets the period),
        ``profile`` (``("curvature", {...})`` or the campaign's ``{"curvature": {...}}``).

    Examples
    --------
    Stanley's first command on the lane change at 20 km/h, the car 0.5 m right of the start:

    >>> import pathbench as pb
    >>> ctrl = pb.Controller(tracker="stanley", vehicle="e2o", course="lane_change",
    ...                      speed_kmh=20)
    >>> ctrl.reset(speed=20 / 3.6)
    >>> steer, throttle = ctrl.step({"t": 0.0, "x": 0.0, "y": -0.5, "yaw": 0.0,
    ...                              "vx": 20 / 3.6, "vy": 0.0, "yaw_rate": 0.0, "steer": 0.0})
    >>> round(steer, 4), round(throttle, 4)  # [rad] left, [-]
    (0.1884, 0.0662)
    >>> ctrl.dt, round(ctrl.cte, 3)  # the control period [s], the CG's cross-track error [m]
    (0.02, -0.5)
    """

    def __init__(
        self,
        tracker: str = "stanley",
        vehicle: str | VehicleParams = "e2o",
        course: Any = "lane_change",
        speed_kmh: float = 20.0,
        **spec: Any,
    ) -> None:
        prof = spec.get("profile")
        if isinstance(prof, Mapping):  # the campaign's form: {curvature: {a_lat_max: 2}}
            if len(prof) != 1:
                from pathbench.core.errors import ConfigError

                raise ConfigError(
                    "expected one profile: {name: {parameters}}",
                    key="profile",
                    hint="e.g. {'curvature': {'a_lat_max': 2.0}}",
                )
            spec["profile"] = next(iter(prof.items()))
        self.spec = RunSpec.create(
            course=course, speed_kmh=speed_kmh, tracker=tracker, vehicle=vehicle, **spec
        )
        self.path: Path = self.spec.course.path
        self.vehicle: VehicleParams = self.spec.vehicle
        #: the control period [s]: call :meth:`step` once per period
        self.dt: float = self.spec.dt_control
        self.tracker, self.speed = self.spec.controllers()
        ref = self.spec.reference()
        self._vref: Callable[[float], float] = (
            ref if callable(ref) else (lambda _t, _v=float(ref): _v)
        )
        self._by_s = bool(getattr(ref, "by_distance", False))
        self._obs = Observation()
        self.reset()

    def reset(self, speed: float = 0.0) -> None:
        """Start a run: forget the controllers' state; ``speed`` [m/s], the car's speed now
        (the speed controller starts at the throttle that holds it, as a rolling start in
        ``simulate`` does)."""
        self.tracker.reset()
        pt = Powertrain(self.vehicle, self.spec.sim.dt)
        f0 = resistance_force(self.vehicle, speed) if speed > 0 else 0.0
        self.speed.reset(pt.throttle_for(f0, speed) if speed > 0 else 0.0)
        self._hint = 0.0
        #: the CG's arc length [m] and cross-track error [m] (left positive) at the last step
        self.s = 0.0
        self.cte = 0.0
        #: the reference speed [m/s] at the last step
        self.v_ref = self._vref(0.0)

    def step(self, observation: Observation | Mapping[str, float]) -> tuple[float, float]:
        """The commands for this control instant: ``(steer, throttle)`` (module docstring:
        units and frames).

        Raises
        ------
        KeyError
            A mapping lacks a field of :data:`FIELDS`.
        ValueError
            The tracker returned a non-finite angle (``simulate`` would end the run as
            diverged).
        """
        obs = self._obs
        if isinstance(observation, Observation):
            for f in FIELDS:
                setattr(obs, f, getattr(observation, f))
        else:
            for f in FIELDS:
                setattr(obs, f, float(observation[f]))
        ref = self.path.project(obs.x, obs.y, self._hint)
        self._hint = self.s = ref.s
        self.cte = ref.cte
        vr = self._vref(ref.s) if self._by_s else self._vref(obs.t)
        obs.v_ref = self.v_ref = vr
        d = self.tracker.steer(obs, self.path)
        lim = self.vehicle.max_steer
        if d != d:
            raise ValueError(f"tracker returned a non-finite steering command at t = {obs.t:.2f} s")
        d = min(max(d, -lim), lim)
        return d, float(self.speed.command(vr, obs, self.dt))

    def reference_speed(self, at: float) -> float:
        """The reference speed [m/s] at time ``at`` [s], or at arc length ``at`` [m] for a
        profile by distance (``simulate``'s rolling start begins at ``reference_speed(0)``)."""
        return float(self._vref(at))

    @property
    def done(self) -> bool:
        """Whether the CG has reached the end of the course (``simulate`` ends there)."""
        return self.s >= self.path.length
