"""Simulated sensors and an extended Kalman filter for localisation.

With ``estimator: ekf`` the trackers and the speed controller no longer see the
true state: they see the estimate of an EKF that fuses

* a **wheel encoder**: forward speed ``vx (1 + scale_error) + noise``;
* an **IMU**: yaw rate ``r + bias + noise`` and lateral acceleration
  ``a_y + bias + noise``;
* optionally **GNSS**: CG position ``(x, y) + bias + noise``;

each sampled at its own rate (a whole number of simulation steps). The accelerometer
reads the kinematic lateral acceleration ``v̇y + vx r`` (on a banked road a real one
would also sense the bank's share of gravity; it is not fused by default). Biases and
scale errors are fixed per run (the configured values); the noise is white and
Gaussian, drawn from a generator seeded by the job. The measured road-wheel angle
is passed through exactly.

EKF
---
State ``[x, y, ψ, w, r, b, g]``: CG position [m], yaw [rad], wheel speed ``w``
[m/s] (what a perfect encoder would read), yaw rate [rad/s], gyro bias ``b``
[rad/s] and the ratio ``g`` of ground speed to wheel speed [-], so the speed over
ground is ``v = g w``. ``b`` and ``g`` are constants with priors
``ekf_gyro_bias_std`` and ``ekf_scale_std``; only GNSS makes them observable.
Without it they keep their priors and the covariance grows with the drift that dead
reckoning can have. (Estimating ``v`` and a scale ``e`` with an encoder model
``v (1 + e)`` instead lets the linearisation invent information along the
unobservable direction: the estimate of ``e`` drifted steadily and the filter
became over-confident. With ``w`` and ``g`` every measurement is linear in the
state and ``g`` enters only the motion model.) The process model (Euler over the
IMU step ``Δt``) has constant speed and yaw rate, with the velocity along
``ψ + β``::

    x ← x + v cos(ψ + β) Δt      y ← y + v sin(ψ + β) Δt      ψ ← ψ + r Δt
    w ← w + n_w                  r ← r + n_r                  b ← b      g ← g

with white accelerations ``n_w ~ N(0, σ_a² Δt)``, ``n_r ~ N(0, σ_α² Δt)`` and the
steady-state sideslip of the nominal vehicle (Rajamani 2012, ch. 3, steady-state
cornering, with per-axle stiffness and curvature ``κ = r / v``)::

    β = κ (lr − m lf v² / (cr L))

(without ``β`` a car cornering at constant speed is dead-reckoned along its nose, not
its velocity). Measurements: encoder ``w`` (it reads ``vx = v cos β`` — within
0.2 % of ``v`` for ``|β| < 0.06`` rad), gyro ``r + b``, GNSS ``(x, y)``, and, only
with ``ekf_use_lat_accel``, the accelerometer as ``v r`` with its noise inflated by
``ay_model_std`` for the unmodelled ``v̇y``. The accelerometer is off by default:
fused, it makes the gyro bias and the speed ratio observable through ``a_y = v r``, a
model that is wrong whenever ``v̇y ≠ 0`` (entering and leaving turns); those constant
states keep that error, and heading and distance drift (with both held fixed, fusing a
perfect accelerometer is harmless). Even with perfect sensors the end-point error on
the 235 m loop rises from 0.003 m to 2.1 m; with the default sensors (20 km/h, Stanley,
5 seeds, no GNSS) from 0.72 to 3.1 m on the lane change, 0.38 to 2.4 m on the loop and
0.93 to 5.3 m on the sinusoid. (Estimating ``v̇y`` would need a lateral dynamic model in the filter.)

Speed: :class:`SensorSuite` runs each simulation step's predict and updates as **one**
CasADi Function of the same equations (:func:`pathbench.control.ekf_fused.filter_step`,
compiled to C by :mod:`pathbench.core.codegen` when a compiler is found), called through its
buffer with the state and covariance held in two pairs of arrays used in turn, so a step
converts no arguments and copies nothing. :class:`Ekf`'s methods are the NumPy reference it is
tested against (the same estimate to 1e-9 over a run).

The filter is not told the biases; they are what makes dead reckoning drift, as on
the paper's car (1.2 m over a 235 m loop). The paper's filter has the five states
``x, y, ψ, v, r``; ``b`` and ``g`` are what lets GNSS correct heading and distance
and what keeps the covariance honest without it.
"""

from __future__ import annotations

import math
import random

import numpy as np

from pathbench.control.ekf_fused import STEP_M, filter_step
from pathbench.control.sensors import ESTIMATORS, SensorSpec, estimator_rule  # noqa: F401 (re-exported)
from pathbench.core import codegen
from pathbench.model.vehicle.params import VehicleParams


class Ekf:
    """Extended Kalman filter over ``[x, y, yaw, w, r, b, g]`` (see the module docstring).

    Parameters
    ----------
    spec
        Sensor noise (the filter's measurement covariances) and process noise.
    vehicle
        Nominal vehicle (for the sideslip model).
    state
        Initial estimate ``(x, y, yaw, v, r)``; the gyro bias starts at 0 and the
        ground/wheel speed ratio at 1.
    cov
        Initial covariance (7 × 7); default: ``init_*_std`` of the spec, loose
        speed and yaw-rate variances (the first samples set them) and the priors
        ``ekf_gyro_bias_std`` and ``ekf_scale_std``.
    """

    N = 7

    def __init__(
        self,
        spec: SensorSpec,
        vehicle: VehicleParams,
        state: tuple[float, float, float, float, float],
        cov: np.ndarray | None = None,
    ) -> None:
        self.spec = spec
        self.lr = vehicle.lr
        self.c_beta = vehicle.mass * vehicle.lf / (vehicle.cr * vehicle.wheelbase)
        self.x = np.array([*state, 0.0, 1.0], dtype=float)
        if cov is None:
            p0 = max(spec.init_pos_std, 1e-3) ** 2
            y0 = max(spec.init_yaw_std, 1e-4) ** 2
            b0 = max(spec.ekf_gyro_bias_std, 1e-9) ** 2
            g0 = max(spec.ekf_scale_std, 1e-9) ** 2
            # speed and yaw rate are left to the first encoder and gyro samples
            cov = np.diag([p0, p0, y0, 0.5**2, 0.1**2, b0, g0])
        self.P = np.array(cov, dtype=float)
        self.r_enc = spec.encoder_std**2 + 1e-6
        self.r_gyro = spec.gyro_std**2 + 1e-8
        self.r_acc = spec.accel_std**2 + spec.ay_model_std**2 + 1e-6
        self.r_gnss = spec.gnss_std**2 + 1e-6
        self._qa = spec.ekf_accel_std**2
        self._qr = spec.ekf_yaw_accel_std**2
        self._F = np.eye(self.N)
        self._h_x = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        self._h_y = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])

    # ---------------------------------------------------------------- model
    def sideslip(self, v: float, r: float) -> tuple[float, float, float]:
        """(β, ∂β/∂v, ∂β/∂r): steady-state sideslip [rad] of the nominal car."""
        if v < 1.0:  # walking pace: kinematic sideslip at v = 1 m/s, no v-derivative
            vv, dv = 1.0, 0.0
        else:
            vv, dv = v, 1.0
        a = self.lr / vv - self.c_beta * vv
        beta = r * a
        if abs(beta) > 0.3:
            return math.copysign(0.3, beta), 0.0, 0.0
        return beta, dv * r * (-self.lr / (vv * vv) - self.c_beta), a

    @property
    def speed(self) -> float:
        """Estimated speed over ground ``v = g w`` [m/s]."""
        return float(self.x[6] * self.x[3])

    def predict(self, dt: float) -> None:
        """Propagate the estimate and its covariance over ``dt`` [s]."""
        x = self.x
        yaw, w, r, g = float(x[2]), float(x[3]), float(x[4]), float(x[6])
        v = g * w
        beta, db_dv, db_dr = self.sideslip(v, r)
        th = yaw + beta
        c, s = math.cos(th), math.sin(th)
        x[0] += v * c * dt
        x[1] += v * s * dt
        x[2] += r * dt
        # d(v cos θ)/dv and d(v sin θ)/dv, then the chain rule through v = g w
        dcx = c - v * s * db_dv
        dcy = s + v * c * db_dv
        F = self._F
        F[0, 2] = -v * s * dt
        F[0, 3] = g * dcx * dt
        F[0, 4] = -v * s * db_dr * dt
        F[0, 6] = w * dcx * dt
        F[1, 2] = v * c * dt
        F[1, 3] = g * dcy * dt
        F[1, 4] = v * c * db_dr * dt
        F[1, 6] = w * dcy * dt
        F[2, 4] = dt
        P = F @ self.P @ F.T
        q = self._qr
        P[3, 3] += self._qa * dt
        P[4, 4] += q * dt
        # the yaw-acceleration noise integrated into yaw over the step
        P[2, 2] += q * dt**3 / 3.0
        P[2, 4] += q * dt**2 / 2.0
        P[4, 2] += q * dt**2 / 2.0
        self.P = 0.5 * (P + P.T)

    def _update(self, h: np.ndarray, innovation: float, r: float) -> None:
        """Scalar measurement update with the row ``h``."""
        P = self.P
        ph = P @ h
        self._gain(ph, float(h @ ph) + r, innovation)

    def _gain(self, ph: np.ndarray, s: float, innovation: float) -> None:
        k = ph / s
        self.x += k * innovation
        self.P -= np.outer(k, ph)  # symmetric up to rounding; predict() re-symmetrises

    def update_speed(self, z: float) -> None:
        """Wheel-encoder forward speed [m/s], modelled as the wheel speed ``w``."""
        ph = self.P[:, 3].copy()  # P h for h = e_3
        self._gain(ph, float(ph[3]) + self.r_enc, z - float(self.x[3]))

    def update_yaw_rate(self, z: float) -> None:
        """Gyro yaw rate [rad/s], modelled as ``r + b``."""
        P = self.P
        ph = P[:, 4] + P[:, 5]  # P h for h = e_4 + e_5
        self._gain(ph, float(ph[4] + ph[5]) + self.r_gyro, z - float(self.x[4] + self.x[5]))

    def update_lat_accel(self, z: float) -> None:
        """Accelerometer lateral acceleration [m/s²], modelled as ``v r = g w r``."""
        w, r, g = float(self.x[3]), float(self.x[4]), float(self.x[6])
        h = np.array([0.0, 0.0, 0.0, g * r, g * w, 0.0, w * r])
        self._update(h, z - g * w * r, self.r_acc)

    def update_position(self, zx: float, zy: float) -> None:
        """GNSS CG position [m] (two independent scalar updates)."""
        self._update(self._h_x, zx - float(self.x[0]), self.r_gnss)
        self._update(self._h_y, zy - float(self.x[1]), self.r_gnss)

    def physical(self) -> tuple[np.ndarray, np.ndarray]:
        """Mean and covariance of ``(x, y, yaw, v, r)`` (``v = g w`` linearised)."""
        x = self.x
        J = np.zeros((5, self.N))
        J[0, 0] = J[1, 1] = J[2, 2] = J[4, 4] = 1.0
        J[3, 3] = x[6]
        J[3, 6] = x[3]
        mean = np.array([x[0], x[1], x[2], x[6] * x[3], x[4]])
        return mean, J @ self.P @ J.T

    def nees(self, truth: tuple[float, float, float, float, float]) -> float:
        """Normalised estimation error squared ``eᵀ P⁻¹ e`` of ``(x, y, yaw, v, r)``
        against the true values."""
        mean, cov = self.physical()
        e = np.array(truth, dtype=float) - mean
        e[2] = (e[2] + math.pi) % (2.0 * math.pi) - math.pi
        return float(e @ np.linalg.solve(cov, e))


class SensorSuite:
    """Samples the sensors from the true state and runs the EKF on them.

    Parameters
    ----------
    spec
        Sensors and filter tuning.
    vehicle
        Nominal vehicle (the filter's model).
    dt
        Simulation step [s]; every rate must be a whole number of steps.
    seed
        Seed of the sensor-noise generator.
    state
        True initial state ``(x, y, yaw, v, r)``; the estimate starts from it plus
        ``init_pos_std`` / ``init_yaw_std`` errors.
    fast
        Fuse each step with :func:`~pathbench.control.ekf_fused.filter_step` (False: the NumPy
        reference methods of :class:`Ekf`; the same numbers to rounding, 4x slower).
    """

    def __init__(
        self,
        spec: SensorSpec,
        vehicle: VehicleParams,
        dt: float,
        seed: int,
        state: tuple[float, float, float, float, float],
        fast: bool = True,
    ) -> None:
        self.spec = spec
        self.dt = dt
        self.n_enc, self.n_imu, self.n_gnss = spec.periods(dt)
        self.gauss = random.Random(seed).gauss
        g = self.gauss
        x, y, yaw, v, r = state
        start = (
            x + g(0.0, spec.init_pos_std),
            y + g(0.0, spec.init_pos_std),
            yaw + g(0.0, spec.init_yaw_std),
            v,
            r,
        )
        self.ekf = ekf = Ekf(spec, vehicle, start)
        self._enc = (1.0 + spec.encoder_scale_error, spec.encoder_std)
        self._gyro = (spec.gyro_bias, spec.gyro_std)
        self._acc = (spec.accel_bias, spec.accel_std)
        self.use_ay = spec.ekf_use_lat_accel
        # the fused step: state and covariance in two pairs of arrays used in turn
        # (A reads pair 0 and writes pair 1, B the reverse), the Ekf viewing the current
        fn = filter_step() if fast else None
        self._fast = fn is not None
        if fn is not None:
            pairs = [
                (np.array(ekf.x), np.array(ekf.P).ravel(order="F")),
                (np.zeros(7), np.zeros(49)),
            ]
            self._m = np.zeros(len(STEP_M))
            self._m[0] = self.n_imu * dt  # the prediction interval
            consts = np.array(
                [ekf.lr, ekf.c_beta, ekf._qa, ekf._qr, ekf.r_enc, ekf.r_gyro, ekf.r_acc, ekf.r_gnss]
            )
            self._pairs = pairs
            self._bound = [
                codegen.BufferedCall(fn, [*pairs[i], self._m, consts], list(pairs[1 - i]))
                for i in (0, 1)
            ]
            # pure arithmetic cannot fail: call the buffers directly, without a status check
            self._evals = [b.evaluate for b in self._bound]
            self._views = [(xa, pa.reshape((7, 7), order="F")) for xa, pa in pairs]
            self._cur = 0
            ekf.x, ekf.P = self._views[0]

    def step(self, k: int, x: float, y: float, vx: float, r: float, lat_accel: float) -> None:
        """Sensors due at simulation step ``k`` measure the true state; the EKF fuses them.

        The filter predicts at the IMU rate (to the time of each IMU sample), then
        applies the measurements taken at this step.
        """
        if self._fast:
            self._step_fast(k, x, y, vx, r, lat_accel)
            return
        if k % self.n_imu == 0 and k > 0:
            self.ekf.predict(self.n_imu * self.dt)
        g = self.gauss
        ekf = self.ekf
        if k % self.n_imu == 0:
            ekf.update_yaw_rate(r + self._gyro[0] + g(0.0, self._gyro[1]))
            ay = lat_accel + self._acc[0] + g(0.0, self._acc[1])
            if self.use_ay:
                ekf.update_lat_accel(ay)
        if k % self.n_enc == 0:
            ekf.update_speed(vx * self._enc[0] + g(0.0, self._enc[1]))
        if self.n_gnss and k % self.n_gnss == 0 and k > 0:
            sp = self.spec
            ekf.update_position(
                x + sp.gnss_bias_x + g(0.0, sp.gnss_std), y + sp.gnss_bias_y + g(0.0, sp.gnss_std)
            )

    def _step_fast(self, k: int, x: float, y: float, vx: float, r: float, lat_accel: float) -> None:
        """:meth:`step` as one call of the fused filter step (the same random draws)."""
        imu = k % self.n_imu == 0
        enc = k % self.n_enc == 0
        gnss = self.n_gnss != 0 and k % self.n_gnss == 0 and k > 0
        if not (imu or enc or gnss):
            return
        g = self.gauss
        m = self._m  # [dt, z_gyro, z_ay, z_enc, z_x, z_y, predict, gyro, ay, enc, gnss]
        if imu:
            m[1] = r + self._gyro[0] + g(0.0, self._gyro[1])
            m[2] = lat_accel + self._acc[0] + g(0.0, self._acc[1])
            m[6] = 1.0 if k > 0 else 0.0
            m[7] = 1.0
            m[8] = 1.0 if self.use_ay else 0.0
        else:
            m[6] = m[7] = m[8] = 0.0
        if enc:
            m[3] = vx * self._enc[0] + g(0.0, self._enc[1])
            m[9] = 1.0
        else:
            m[9] = 0.0
        if gnss:
            sp = self.spec
            m[4] = x + sp.gnss_bias_x + g(0.0, sp.gnss_std)
            m[5] = y + sp.gnss_bias_y + g(0.0, sp.gnss_std)
            m[10] = 1.0
        else:
            m[10] = 0.0
        self._evals[self._cur]()
        self._cur = cur = 1 - self._cur
        self.ekf.x, self.ekf.P = self._views[cur]

    def estimate(self) -> tuple[float, float, float, float, float, float]:
        """(x, y, yaw, vx, vy, r) as a controller sees it (body velocities from v and β)."""
        x, y, yaw, w, r, _, g = self.ekf.x.tolist()
        v = g * w
        beta = self.ekf.sideslip(v, r)[0]
        return x, y, yaw, v * math.cos(beta), v * math.sin(beta), r
