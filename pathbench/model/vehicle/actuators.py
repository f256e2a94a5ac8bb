"""Actuator models: steering and powertrain.

Both advance once per simulation step ``dt``.

Steering (road-wheel angle), in this order:

1. transport delay ``steer_delay`` (rounded to whole simulation steps);
2. deadband ``steer_deadband``: the actuator keeps its last accepted target
   until a command differs from it by more than the deadband (so, from straight
   ahead, small angles are not executed — the paper's real steering column);
3. angle limit ``±max_steer`` on the target;
4. first-order lag ``steer_tau`` (exact discretisation), then
5. rate limit ``±max_steer_rate``.

The actuator returns the angle at the start of the step and its rate over the
step, so the vehicle model sees a steering angle that is continuous in time.

Powertrain: throttle/brake ``u ∈ [−1, 1]``; ``u ≥ 0`` asks for ``u·max_drive_force``
(capped by ``max_drive_power / v``), ``u < 0`` for ``u·max_brake_force``; the
force follows with a first-order lag ``powertrain_tau``.
"""

from __future__ import annotations

import math

import numpy as np

from pathbench.model.vehicle.params import G, VehicleParams

#: the steering actuator's state array: its constants, its state, then the command queue
#: (a ring buffer of ``(due step, command)`` pairs)
STEER = (
    "dt",
    "max",
    "rate",
    "deadband",
    "delay",
    "a",
    "ideal",
    "delta",
    "target",
    "step",
    "head",
    "pending",
)
#: the powertrain's state array
POWER = ("drive", "power", "brake", "a", "force")


def steer_reset(sa: np.ndarray, delta: float) -> None:
    """Start at angle ``delta`` [rad] with no pending commands."""
    sa[7] = delta
    sa[8] = delta
    sa[9] = 0.0
    sa[10] = 0.0
    sa[11] = 0.0


def steer_command(sa: np.ndarray, cmd: float) -> None:
    """Issue a steering command [rad]; it acts after the transport delay."""
    cap = (sa.shape[0] - 12) // 2
    if sa[11] >= cap:
        raise ValueError("steering actuator: more commands pending than its queue holds")
    i = (int(sa[10]) + int(sa[11])) % cap
    sa[12 + 2 * i] = sa[9] + sa[4]
    sa[13 + 2 * i] = cmd
    sa[11] += 1.0


def steer_advance(sa: np.ndarray) -> tuple[float, float]:
    """Advance one step: returns (angle at step start [rad], rate over the step [rad/s])."""
    cap = (sa.shape[0] - 12) // 2
    head = int(sa[10])
    while sa[11] > 0.0 and sa[12 + 2 * head] <= sa[9]:
        cmd = sa[13 + 2 * head]
        head = (head + 1) % cap
        sa[11] -= 1.0
        if abs(cmd - sa[8]) > sa[3]:
            m = sa[1]
            sa[8] = m if cmd > m else (-m if cmd < -m else cmd)
    sa[10] = head
    sa[9] += 1.0
    d0 = sa[7]
    if sa[6] != 0.0:
        sa[7] = sa[8]
        return sa[8], 0.0
    rate = sa[5] * (sa[8] - d0) / sa[0]
    lim = sa[2]
    if rate > lim:
        rate = lim
    elif rate < -lim:
        rate = -lim
    sa[7] = d0 + rate * sa[0]
    return d0, rate


def pt_demand(pa: np.ndarray, u: float, vx: float) -> float:
    """Force [N] demanded by throttle/brake ``u`` at speed ``vx`` [m/s] (before the lag)."""
    if u >= 0.0:
        u = 1.0 if u > 1.0 else u
        f = u * pa[0]
        cap = pa[1] / vx if vx > 0.1 else pa[1] / 0.1
        return f if f < cap else cap
    u = -1.0 if u < -1.0 else u
    return u * pa[2]


def pt_advance(pa: np.ndarray, u: float, vx: float) -> float:
    """Advance one step with throttle/brake ``u``; returns the force [N] for the step."""
    pa[4] += pa[3] * (pt_demand(pa, u, vx) - pa[4])
    return pa[4]


SIGNATURES = {
    "steer_reset": "void(float64[::1], float64)",
    "steer_command": "void(float64[::1], float64)",
    "steer_advance": "UniTuple(float64, 2)(float64[::1])",
    "pt_demand": "float64(float64[::1], float64, float64)",
    "pt_advance": "float64(float64[::1], float64, float64)",
}


class SteeringActuator:
    """Steering actuator (delay, deadband, angle limit, lag, rate limit).

    Its state is one float array (:data:`STEER`, then the queue), advanced by
    :func:`steer_command` and :func:`steer_advance` — the functions the compiled loop runs.

    Parameters
    ----------
    params
        Vehicle parameters (``max_steer``, ``max_steer_rate``, ``steer_tau``,
        ``steer_delay``, ``steer_deadband``).
    dt
        Simulation step [s].
    ideal
        If true, the angle follows the command at once: no transport delay, no
        deadband, no lag, no rate limit (only the angle limit applies).
    """

    __slots__ = ("state",)

    def __init__(self, params: VehicleParams, dt: float, *, ideal: bool = False) -> None:
        delay = 0 if ideal else int(round(params.steer_delay / dt))
        a = 1.0 - math.exp(-dt / params.steer_tau) if params.steer_tau > 0 else 1.0
        # the queue holds delay + 2 commands: the closed loop issues at most one per
        # control period (one per step at most); more pending at once is an error
        self.state = np.zeros(12 + 2 * (delay + 2))
        deadband = 0.0 if ideal else params.steer_deadband
        self.state[:7] = (
            dt,
            params.max_steer,
            params.max_steer_rate,
            deadband,
            delay,
            a,
            float(ideal),
        )
        self.reset()

    @property
    def delta(self) -> float:
        """The angle now [rad]."""
        return float(self.state[7])

    def reset(self, delta: float = 0.0) -> None:
        """Start at angle ``delta`` [rad] with no pending commands."""
        steer_reset(self.state, delta)

    def command(self, cmd: float) -> None:
        """Issue a steering command [rad]; it acts after the transport delay (at most one
        per step: ``ValueError`` when more than ``delay + 2`` are pending)."""
        steer_command(self.state, cmd)

    def advance(self) -> tuple[float, float]:
        """Advance one step: returns (angle at step start [rad], rate over the step [rad/s])."""
        return steer_advance(self.state)


class Powertrain:
    """Throttle/brake → longitudinal force with a first-order lag.

    Its state is one float array (:data:`POWER`), advanced by :func:`pt_advance`.

    Parameters
    ----------
    params
        Vehicle parameters (``max_drive_force``, ``max_drive_power``,
        ``max_brake_force``, ``powertrain_tau``).
    dt
        Simulation step [s].
    """

    __slots__ = ("state",)

    def __init__(self, params: VehicleParams, dt: float) -> None:
        tau = params.powertrain_tau
        a = 1.0 - math.exp(-dt / tau) if tau > 0 else 1.0
        self.state = np.array(
            [params.max_drive_force, params.max_drive_power, params.max_brake_force, a, 0.0]
        )

    @property
    def force(self) -> float:
        """The force now [N]."""
        return float(self.state[4])

    def reset(self, force: float = 0.0) -> None:
        """Start with longitudinal force ``force`` [N]."""
        self.state[4] = force

    def demand(self, u: float, vx: float) -> float:
        """Force [N] demanded by throttle/brake ``u`` at speed ``vx`` [m/s] (before the lag)."""
        return pt_demand(self.state, u, vx)

    def advance(self, u: float, vx: float) -> float:
        """Advance one step with throttle/brake ``u``; returns the force [N] for the step."""
        return pt_advance(self.state, u, vx)

    def throttle_for(self, force: float, vx: float) -> float:
        """Throttle that demands ``force`` [N] at speed ``vx`` (inverse of :meth:`demand`)."""
        if force >= 0.0:
            return min(force / self.state[0], 1.0)
        return max(force / self.state[2], -1.0)


def resistance_force(params: VehicleParams, vx: float) -> float:
    """Rolling resistance plus drag at steady speed ``vx`` [m/s] → force [N]."""
    return params.c_rr * params.mass * G + params.drag_coeff * vx * vx
