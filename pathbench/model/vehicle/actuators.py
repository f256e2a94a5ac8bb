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
from collections import deque

from pathbench.model.vehicle.params import G, VehicleParams


class SteeringActuator:
    """Steering actuator (delay, deadband, angle limit, lag, rate limit).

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

    __slots__ = (
        "_a",
        "_db",
        "_delay",
        "_dt",
        "_ideal",
        "_max",
        "_queue",
        "_rate",
        "_step",
        "_target",
        "delta",
    )

    def __init__(self, params: VehicleParams, dt: float, *, ideal: bool = False) -> None:
        self._dt = dt
        self._max = params.max_steer
        self._rate = params.max_steer_rate
        self._db = 0.0 if ideal else params.steer_deadband
        self._delay = 0 if ideal else int(round(params.steer_delay / dt))
        self._a = 1.0 - math.exp(-dt / params.steer_tau) if params.steer_tau > 0 else 1.0
        self._ideal = ideal
        self._queue: deque[tuple[int, float]] = deque()
        self.reset()

    def reset(self, delta: float = 0.0) -> None:
        """Start at angle ``delta`` [rad] with no pending commands."""
        self.delta = delta
        self._target = delta
        self._queue.clear()
        self._step = 0

    def command(self, cmd: float) -> None:
        """Issue a steering command [rad]; it acts after the transport delay."""
        self._queue.append((self._step + self._delay, cmd))

    def advance(self) -> tuple[float, float]:
        """Advance one step: returns (angle at step start [rad], rate over the step [rad/s])."""
        q = self._queue
        while q and q[0][0] <= self._step:
            cmd = q.popleft()[1]
            if abs(cmd - self._target) > self._db:
                m = self._max
                self._target = m if cmd > m else (-m if cmd < -m else cmd)
        self._step += 1
        d0 = self.delta
        if self._ideal:
            self.delta = self._target
            return self._target, 0.0
        rate = self._a * (self._target - d0) / self._dt
        lim = self._rate
        if rate > lim:
            rate = lim
        elif rate < -lim:
            rate = -lim
        self.delta = d0 + rate * self._dt
        return d0, rate


class Powertrain:
    """Throttle/brake → longitudinal force with a first-order lag.

    Parameters
    ----------
    params
        Vehicle parameters (``max_drive_force``, ``max_drive_power``,
        ``max_brake_force``, ``powertrain_tau``).
    dt
        Simulation step [s].
    """

    __slots__ = ("_a", "_brake", "_drive", "_power", "force")

    def __init__(self, params: VehicleParams, dt: float) -> None:
        self._drive = params.max_drive_force
        self._power = params.max_drive_power
        self._brake = params.max_brake_force
        tau = params.powertrain_tau
        self._a = 1.0 - math.exp(-dt / tau) if tau > 0 else 1.0
        self.force = 0.0

    def reset(self, force: float = 0.0) -> None:
        """Start with longitudinal force ``force`` [N]."""
        self.force = force

    def demand(self, u: float, vx: float) -> float:
        """Force [N] demanded by throttle/brake ``u`` at speed ``vx`` [m/s] (before the lag)."""
        if u >= 0.0:
            u = 1.0 if u > 1.0 else u
            f = u * self._drive
            cap = self._power / vx if vx > 0.1 else self._power / 0.1
            return f if f < cap else cap
        u = -1.0 if u < -1.0 else u
        return u * self._brake

    def advance(self, u: float, vx: float) -> float:
        """Advance one step with throttle/brake ``u``; returns the force [N] for the step."""
        self.force += self._a * (self.demand(u, vx) - self.force)
        return self.force

    def throttle_for(self, force: float, vx: float) -> float:
        """Throttle that demands ``force`` [N] at speed ``vx`` (inverse of :meth:`demand`)."""
        if force >= 0.0:
            return min(force / self._drive, 1.0)
        return max(force / self._brake, -1.0)


def resistance_force(params: VehicleParams, vx: float) -> float:
    """Rolling resistance plus drag at steady speed ``vx`` [m/s] → force [N]."""
    return params.c_rr * params.mass * G + params.drag_coeff * vx * vx
