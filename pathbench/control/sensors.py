"""The sensors a car carries and the estimator that reads them: :class:`SensorSpec` (rates,
noise, biases and GNSS of the encoder, IMU and GNSS the EKF of
:mod:`pathbench.control.estimation` fuses) and :func:`estimator_rule` (which estimator a run
may use with which sensors). Re-exported by :mod:`pathbench.control.estimation`."""

from __future__ import annotations

from dataclasses import dataclass, field

from pathbench.core.config import ParamError, require, whole_steps

ESTIMATORS = ("truth", "ekf")


def estimator_rule(
    estimators: list[str] | tuple[str, ...], sensors_given: bool, noise_active: bool
) -> tuple[str, str, str] | None:
    """The one rule on what the controllers see, for a campaign, a run or the simulator.

    Parameters
    ----------
    estimators
        The estimators asked for (``truth``, ``ekf``; a campaign may sweep both).
    sensors_given
        Sensor settings were given.
    noise_active
        White observation noise on the true state was asked for.

    Returns
    -------
    (key, message, hint) of the rule broken, or None: an unknown estimator; sensor
    settings without the EKF (only the EKF reads sensors); white noise together with
    the EKF (the EKF's sensors carry their own noise).
    """
    for name in estimators:
        if name not in ESTIMATORS:
            from pathbench.core.registry import suggest

            hint = suggest(str(name), list(ESTIMATORS))
            return (
                "estimator",
                f"unknown estimator {name!r} (known: {', '.join(ESTIMATORS)})",
                hint if hint.startswith("did you mean") else "",
            )
    if sensors_given and "ekf" not in estimators:
        return ("sensors", "sensors are read only by the EKF", "add the estimator ekf")
    if noise_active and "ekf" in estimators:
        return (
            "noise",
            "white observation noise and the EKF exclude each other",
            "model the sensors' noise in the sensor settings instead",
        )
    return None


@dataclass(frozen=True)
class SensorSpec:
    """Sensor noise, bias and rates, and the EKF's tuning (SI units).

    The defaults are a plausible automotive set: a wheel encoder good to 2 cm/s,
    a MEMS gyro with 0.005 rad/s white noise at 100 Hz (angle random walk
    ≈ 1.7 °/√h) and a residual bias of 3e-4 rad/s (≈ 60 °/h), no GNSS.
    """

    encoder_hz: float = field(default=50.0, metadata={"doc": "wheel-encoder rate", "unit": "Hz"})
    encoder_std: float = field(default=0.02, metadata={"doc": "encoder speed noise", "unit": "m/s"})
    encoder_scale_error: float = field(
        default=0.005, metadata={"doc": "encoder scale error, reads v (1 + e)", "unit": "-"}
    )
    imu_hz: float = field(
        default=100.0, metadata={"doc": "IMU rate (the EKF predicts at it)", "unit": "Hz"}
    )
    gyro_std: float = field(default=0.005, metadata={"doc": "gyro yaw-rate noise", "unit": "rad/s"})
    gyro_bias: float = field(default=3e-4, metadata={"doc": "gyro yaw-rate bias", "unit": "rad/s"})
    accel_std: float = field(
        default=0.05, metadata={"doc": "lateral accelerometer noise", "unit": "m/s^2"}
    )
    accel_bias: float = field(
        default=0.02, metadata={"doc": "lateral accelerometer bias", "unit": "m/s^2"}
    )
    gnss_hz: float = field(
        default=0.0, metadata={"doc": "GNSS position rate, 0 = no GNSS", "unit": "Hz"}
    )
    gnss_std: float = field(default=0.5, metadata={"doc": "GNSS noise, x and y each", "unit": "m"})
    gnss_bias_x: float = field(
        default=0.0, metadata={"doc": "GNSS position bias in x", "unit": "m"}
    )
    gnss_bias_y: float = field(
        default=0.0, metadata={"doc": "GNSS position bias in y", "unit": "m"}
    )
    ekf_accel_std: float = field(
        default=0.05,
        metadata={"doc": "EKF process noise: longitudinal acceleration", "unit": "m/s^2"},
    )
    ekf_yaw_accel_std: float = field(
        default=0.1, metadata={"doc": "EKF process noise: yaw acceleration", "unit": "rad/s^2"}
    )
    ekf_gyro_bias_std: float = field(
        default=1e-3, metadata={"doc": "EKF prior of the gyro bias", "unit": "rad/s"}
    )
    ekf_scale_std: float = field(
        default=0.01, metadata={"doc": "EKF prior of the encoder scale error", "unit": "-"}
    )
    ekf_use_lat_accel: bool = field(
        default=False,
        metadata={"doc": "EKF fuses the lateral accelerometer (as a_y = v r)", "unit": ""},
    )
    ay_model_std: float = field(
        default=0.2, metadata={"doc": "EKF: model error of a_y = v r", "unit": "m/s^2"}
    )
    init_pos_std: float = field(
        default=0.0,
        metadata={"doc": "initial position error of the estimate, x and y", "unit": "m"},
    )
    init_yaw_std: float = field(
        default=0.0, metadata={"doc": "initial yaw error of the estimate", "unit": "rad"}
    )

    def __post_init__(self) -> None:
        require(
            self,
            positive=("encoder_hz", "imu_hz", "ekf_accel_std", "ekf_yaw_accel_std"),
            non_negative=(
                "encoder_std",
                "gyro_std",
                "accel_std",
                "gnss_hz",
                "gnss_std",
                "ay_model_std",
                "init_pos_std",
                "init_yaw_std",
            ),
        )
        if not self.encoder_scale_error > -1.0:
            raise ParamError("encoder_scale_error", "must be > -1")
        if self.gnss_hz > 0 and not self.gnss_std > 0:
            raise ParamError("gnss_std", "must be > 0 when GNSS is on (gnss_hz > 0)")

    def periods(self, dt: float) -> tuple[int, int, int]:
        """Sample periods of (encoder, IMU, GNSS) in simulation steps (GNSS 0 = off).

        Raises
        ------
        ParamError
            A rate whose period is not a whole number of steps ``dt``.
        """
        enc, imu, gnss = (
            whole_steps(name, getattr(self, name), dt) if getattr(self, name) else 0
            for name in ("encoder_hz", "imu_hz", "gnss_hz")
        )
        return enc, imu, gnss
