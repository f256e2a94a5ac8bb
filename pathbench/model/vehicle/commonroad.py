"""CommonRoad's vehicle models as plants: a car no one here wrote.

The CommonRoad vehicle models (Althoff, Koschi, Manzinger, "CommonRoad: Vehicle Models",
TUM; PyPI ``commonroad-vehicle-models``, BSD) are the field's reference models of a car:
``st`` (single track with linear tyres and load transfer), ``std`` (single track with
Pacejka tyres, combined slip and wheel spin) and ``mb`` (multi-body: 29 states, roll and
pitch of the sprung mass, suspension, four wheels with Pacejka tyres). pathbench runs
*the package's own source*: :func:`rhs` compiles the package's functions with numba
(their code objects, unchanged, with the helpers they call compiled the same way), so what
is simulated is CommonRoad's model, not a port of it; ``tests/test_commonroad.py`` checks
it against the package's Python functions to 1e-9 on random states.

As a plant (:class:`CommonRoadPlant`, ``sim: {model: commonroad_mb}``) the model sits
behind pathbench's own steering actuator and powertrain, exactly as the bicycle does:

* steering: the model's steering-angle state follows the actuator's road-wheel angle (its
  input, the steering velocity, is the actuator's rate plus the correction onto its angle
  over the step; the model's own steering-rate limits are widened to the actuator's, which
  already models the steering system);
* longitudinal: the model's input acceleration is the powertrain force over the mass (the
  model's own acceleration limits stay; it has no aerodynamic drag or rolling resistance of
  its own, which pathbench's powertrain does not add either: the speed controller sees a
  car with less resistance, as a real one would differ);
* the controllers are designed on the nominal :class:`VehicleParams` (for CommonRoad's
  vehicle 2, the BMW 320i, pathbench's ``bmw320i`` preset carries its figures); the plant
  overrides of a campaign (``plant: {…}``) do not reach the model, only the actuators.

Each step integrates the model with RK4 in ``SUBSTEPS`` sub-steps (the wheel-spin and
suspension modes are stiff: a 1 ms sub-step keeps RK4 stable down to walking speed), inside
one compiled function. Road disturbances (external forces) are refused on these plants.
"""

from __future__ import annotations

import collections
import functools
import math
import types
from typing import Any

import numpy as np

#: the CommonRoad models pathbench runs, by the name ``sim.model`` takes
MODELS = {"commonroad_st": "st", "commonroad_std": "std", "commonroad_mb": "mb"}
#: RK4 sub-steps per simulation step (10: 1 ms at the default 10 ms step)
SUBSTEPS = 10
#: positions of (x, y, steering angle, yaw, yaw rate) in every model's state
X, Y, DELTA, YAW, YAW_RATE = 0, 1, 2, 4, 5


def available() -> bool:
    """Whether the CommonRoad vehicle models are installed (``pip install
    'pathbench[commonroad]'``)."""
    try:
        import vehiclemodels  # noqa: F401
    except ImportError:
        return False
    return True


def _require() -> None:
    if not available():
        from pathbench.core.errors import ConfigError

        raise ConfigError(
            "the CommonRoad vehicle models are not installed",
            key="sim.model",
            hint="pip install 'pathbench[commonroad]' (commonroad-vehicle-models)",
        )


def _as_tuple(name: str, obj: Any) -> Any:
    """A CommonRoad parameter object as nested namedtuples of floats (what numba compiles
    attribute access on)."""
    vals: dict[str, Any] = {}
    for k, v in vars(obj).items():
        if k.startswith("_") or v is None:
            continue
        if isinstance(v, bool | int | float):
            vals[k] = float(v)
        else:
            vals[k] = _as_tuple(f"{name}_{k}", v)
    # a module-level class (importable by name), so that numba can cache what it compiles
    cls = globals().get(name)
    if cls is None or cls._fields != tuple(vals):
        cls = collections.namedtuple(name, list(vals))
        cls.__module__ = __name__
        globals()[name] = cls
    return cls(**vals)


def parameters(vehicle: int = 2, *, max_steer: float | None = None) -> tuple[Any, Any]:
    """CommonRoad's parameters of vehicle ``vehicle`` (1 Ford Escort, 2 BMW 320i, 3 VW
    Vanagon): the package's object and its compiled form; with ``max_steer`` [rad] the
    steering limits become pathbench's actuator's (angle ±max_steer, rate unbounded)."""
    _require()
    import importlib

    mod = importlib.import_module(f"vehiclemodels.parameters_vehicle{int(vehicle)}")
    p = getattr(mod, f"parameters_vehicle{int(vehicle)}")()
    if max_steer is not None:
        p.steering.min, p.steering.max = -float(max_steer), float(max_steer)
        p.steering.v_min, p.steering.v_max = -1e3, 1e3
    return p, _as_tuple("P", p)


def _njit(fn: Any, env: dict[str, Any], name: str | None = None) -> Any:
    """``fn``'s own code compiled with the compiled helpers of ``env`` and cached
    (:func:`pathbench.core.jit.compile_copy`). Division by zero gives inf/NaN (numpy's
    rule), which the simulator reports as a diverged run, instead of an exception."""
    from pathbench.core.jit import compile_copy

    return compile_copy(fn, env, name=name, error_model="numpy")


@functools.cache
def rhs(model: str) -> Any:
    """The compiled right-hand side ``f(x, u, p) -> list`` of CommonRoad's model ``model``
    (``st``, ``std``, ``mb``): the package's own functions, compiled by numba."""
    _require()
    import importlib

    import vehiclemodels.utils.acceleration_constraints as ac
    import vehiclemodels.utils.steering_constraints as sc
    import vehiclemodels.utils.tire_model as tm
    import vehiclemodels.utils.vehicle_dynamics_ks_cog as ks

    env: dict[str, Any] = {"sign": _njit(tm.sign, {})}
    tire = types.ModuleType("tire_model")
    for name in ("formula_longitudinal", "formula_lateral", "formula_longitudinal_comb",
                 "formula_lateral_comb"):  # fmt: skip
        setattr(tire, name, _njit(getattr(tm, name), env))
    env["tire_model"] = env["tireModel"] = tire
    env["steering_constraints"] = _njit(sc.steering_constraints, env)
    env["acceleration_constraints"] = _njit(ac.acceleration_constraints, env)
    env["vehicle_dynamics_ks_cog"] = _njit(ks.vehicle_dynamics_ks_cog, env)
    module = importlib.import_module(f"vehiclemodels.vehicle_dynamics_{model}")
    return _njit(getattr(module, f"vehicle_dynamics_{model}"), env)


def _deriv(x: Any, u: Any, p: Any) -> Any:
    """The model's derivative as an array (compiled with ``_rhs`` the model's function)."""
    fx = _rhs(x.copy(), u, p)  # noqa: F821 (a compiled copy's global) — the model may clamp its argument
    out = np.empty(len(x))
    for i in range(len(x)):
        out[i] = fx[i]
    return out


def _rk4(x: Any, u: Any, p: Any, dt: float, n: int) -> None:
    """``n`` RK4 sub-steps of ``dt / n`` in place on ``x`` (compiled with ``_d``)."""
    h = dt / n
    for _ in range(n):
        k1 = _d(x, u, p)  # noqa: F821
        k2 = _d(x + 0.5 * h * k1, u, p)  # noqa: F821
        k3 = _d(x + 0.5 * h * k2, u, p)  # noqa: F821
        k4 = _d(x + h * k3, u, p)  # noqa: F821
        x += (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


@functools.cache
def deriv(model: str) -> Any:
    """``d(x, u, p)``: the state derivative of model ``model`` as an array, compiled."""
    return _njit(_deriv, {"_rhs": rhs(model)}, name=f"_deriv_{model}")


@functools.cache
def stepper(model: str) -> Any:
    """``step(x, u, p, dt, n)``: ``n`` RK4 sub-steps of ``dt / n`` of model ``model`` in
    place on the state array ``x`` (inputs ``u`` held), compiled."""
    return _njit(_rk4, {"_d": deriv(model)}, name=f"_rk4_{model}")


def initial_state(model: str, p: Any, x: float, y: float, yaw: float, v: float) -> np.ndarray:
    """The model's state at a pose and speed, straight ahead (the package's ``init_*``)."""
    import importlib

    init = getattr(importlib.import_module(f"vehiclemodels.init_{model}"), f"init_{model}")
    pose = [x, y, 0.0, v, yaw, 0.0, 0.0]
    return np.array(init(pose) if model == "st" else init(pose, p), dtype=float)


def body_velocity(model: str, s: np.ndarray) -> tuple[float, float]:
    """``(vx, vy)`` at the CG in the body frame [m/s] from a state of ``model``."""
    if model == "mb":
        return float(s[3]), float(s[10])
    beta = float(s[6])  # st, std: speed at the CG and its slip angle
    return float(s[3]) * math.cos(beta), float(s[3]) * math.sin(beta)


class CommonRoadPlant:
    """CommonRoad model ``model`` of vehicle ``vehicle`` as the simulator's plant, with the
    interface of :class:`~pathbench.model.vehicle.models.BicycleModel` (see the module
    docstring for how the actuators drive it).

    Parameters
    ----------
    model
        ``commonroad_st``, ``commonroad_std`` or ``commonroad_mb``.
    vehicle
        CommonRoad's vehicle number (2: the BMW 320i).
    max_steer
        The steering actuator's angle limit [rad].
    """

    def __init__(self, model: str, vehicle: int = 2, *, max_steer: float) -> None:
        self.model = MODELS[model]
        self.params, self._p = parameters(vehicle, max_steer=max_steer)
        self.mass = float(self.params.m)
        self._step = stepper(self.model)
        self._d = deriv(self.model)
        self._u = np.zeros(2)  # the step's inputs, reused
        self._ua = np.zeros(2)  # lateral_accel's, reused
        self.state: np.ndarray | None = None

    def reset(self, x: float, y: float, yaw: float, v: float) -> None:
        """Start at a pose [m, m, rad] and forward speed [m/s], wheels straight."""
        self.state = initial_state(self.model, self.params, x, y, yaw, v)

    def step(
        self,
        x: float,
        y: float,
        yaw: float,
        vx: float,
        vy: float,
        r: float,
        delta: float,
        ddelta: float,
        fx: float,
        dt: float,
    ) -> tuple[float, float, float, float, float, float]:
        """One step of ``dt`` [s] with the actuator's angle ``delta`` [rad] moving at
        ``ddelta`` [rad/s] and the powertrain force ``fx`` [N]; returns the CG's
        ``(x, y, yaw, vx, vy, r)`` (the arguments' state is the model's own, kept here)."""
        s = self.state
        assert s is not None, "reset() first"
        self._u[0] = ddelta + (delta - s[DELTA]) / dt
        self._u[1] = fx / self.mass
        self._step(s, self._u, self._p, dt, SUBSTEPS)
        vx_n, vy_n = body_velocity(self.model, s)
        return float(s[X]), float(s[Y]), float(s[YAW]), vx_n, vy_n, float(s[YAW_RATE])

    def lateral_accel(
        self, vx: float, vy: float, r: float, delta: float, ddelta: float, fx: float
    ) -> float:
        """Body-frame lateral acceleration at the CG [m/s²] of the model's current state."""
        s = self.state
        assert s is not None
        self._ua[0] = ddelta
        self._ua[1] = fx / self.mass
        d = self._d(s, self._ua, self._p)  # the derivative works on a copy of the state
        if self.model == "mb":
            return float(d[10] + s[3] * s[5])
        v, beta = float(s[3]), float(s[6])
        # vy = v sin β, vx = v cos β: a_y = v̇y + vx ψ̇ = v̇ sin β + v cos β (β̇ + ψ̇)
        return float(d[3] * math.sin(beta) + v * math.cos(beta) * (d[6] + s[5]))

    def set_external(self, f_long: float, f_lat: float) -> None:
        raise NotImplementedError("road disturbances act on pathbench's own models only")
