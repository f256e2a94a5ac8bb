"""The time series of one simulated (or recorded) run.

A :class:`Trace` holds one NumPy array per column, sampled at the control rate.
Its columns are those of every trace Parquet file; :data:`COLUMNS` gives each
one's unit and meaning (stored in the Parquet field metadata). Columns are
added, never renamed.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

#: the reason a run that reached the end of its course ends with (``Trace.meta["reason"]``)
END_OF_COURSE = "end of course reached"

#: name -> (unit, description) of every trace column, in file order.
COLUMNS: dict[str, tuple[str, str]] = {
    "t": ("s", "simulation time"),
    "s": ("m", "arc length of the CG's projection on the path"),
    "dist": ("m", "distance travelled by the CG (odometer)"),
    "x": ("m", "CG position x"),
    "y": ("m", "CG position y"),
    "yaw": ("rad", "heading (continuous, not wrapped)"),
    "v": ("m/s", "speed over ground"),
    "vx": ("m/s", "body-frame longitudinal velocity"),
    "vy": ("m/s", "body-frame lateral velocity"),
    "yaw_rate": ("rad/s", "yaw rate"),
    "v_ref": ("m/s", "reference speed"),
    "cte": ("m", "cross-track error of the CG, positive left of the path"),
    "heading_err": ("rad", "yaw minus path heading, wrapped to [-pi, pi)"),
    "kappa": ("1/m", "path curvature at s"),
    "steer_cmd": ("rad", "road-wheel angle commanded by the tracker (saturated)"),
    "steer": (
        "rad",
        "actual road-wheel angle applied over the step that starts at this sample (it then "
        "moves at the actuator's rate until the next step)",
    ),
    "throttle": ("-", "throttle/brake command in [-1, 1]"),
    "lat_accel": ("m/s^2", "lateral acceleration at the CG (body frame)"),
    "ctrl_ms": ("ms", "wall time of the tracker call"),
    "loc_err": ("m", "distance between the position the controllers saw and the true one"),
    "loc_yaw_err": ("rad", "yaw the controllers saw minus the true yaw"),
}

#: columns some runs add (a controller's internal state), with unit and description
EXTRA_COLUMNS: dict[str, tuple[str, str]] = {
    "speed_kp": ("1/(m/s)", "proportional gain of an adaptive speed controller"),
    "speed_ki": ("1/m", "integral gain of an adaptive speed controller"),
    "speed_kd": ("s/(m/s)", "derivative gain of an adaptive speed controller"),
}


class Trace:
    """Columns of one run, as NumPy arrays of equal length.

    Parameters
    ----------
    columns
        ``name -> array``; every name in :data:`COLUMNS` that is given must have
        the same length. Extra columns are kept.
    meta
        Free-form run information (status, reason, course, tracker, …).
    """

    def __init__(self, columns: Mapping[str, Any], meta: Mapping[str, Any] | None = None) -> None:
        self.columns: dict[str, np.ndarray] = {
            k: np.asarray(v, dtype=float) for k, v in columns.items()
        }
        lengths = {len(v) for v in self.columns.values()}
        if len(lengths) > 1:
            raise ValueError(f"trace columns differ in length: {sorted(lengths)}")
        self.meta: dict[str, Any] = dict(meta or {})

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    @property
    def units(self) -> dict[str, str]:
        """Unit of every column (empty for unknown extra columns)."""
        return {k: COLUMNS.get(k, ("", ""))[0] for k in self.columns}

    def to_pandas(self) -> Any:
        """A :class:`pandas.DataFrame` with one column per trace column."""
        import pandas as pd

        return pd.DataFrame(self.columns)

    def __repr__(self) -> str:
        return f"Trace({len(self)} samples, columns={list(self.columns)})"
