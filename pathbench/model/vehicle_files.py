"""Vehicle files: a preset by name, or a YAML file of :class:`VehicleParams` fields.

The vehicle package itself knows nothing of files; this module reads them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pathbench.core import yamlio
from pathbench.core.config import build
from pathbench.core.errors import ConfigError
from pathbench.model.vehicle.params import VEHICLES, VehicleParams


def load_vehicle(spec: str | Path | VehicleParams) -> VehicleParams:
    """A preset by name, or a vehicle YAML file by path.

    The file is a flat mapping of :class:`VehicleParams` fields; ``base: NAME``
    starts from a preset. Every key is checked; unknown keys are refused.

    Parameters
    ----------
    spec
        A preset name (``pathbench list vehicles``), a ``.yaml`` file, or a
        :class:`VehicleParams` (returned as it is).

    Returns
    -------
    VehicleParams
        SI units throughout (kg, m, N/rad, …).

    Raises
    ------
    ConfigError
        Unknown preset (with did-you-mean), unreadable file, bad key or value.

    Examples
    --------
    >>> from pathbench.model.vehicle_files import load_vehicle
    >>> e2o = load_vehicle("e2o")
    >>> e2o.mass, e2o.wheelbase  # [kg], [m]
    (905.0, 1.958)
    >>> round(e2o.top_speed * 3.6, 1)  # [km/h]
    120.8
    >>> load_vehicle("e20")
    Traceback (most recent call last):
    ...
    pathbench.core.errors.UnknownNameError: unknown vehicle 'e20' (did you mean 'e2o'?)
    """
    if isinstance(spec, VehicleParams):
        return spec
    text = str(spec)
    looks_like_file = text.endswith((".yaml", ".yml")) or "/" in text or Path(text).is_file()
    if not looks_like_file:
        return VEHICLES.get(text)
    data = yamlio.load(text)
    if not isinstance(data, dict):
        raise ConfigError("a vehicle file must be a mapping of parameters", file=text, line=1)
    data = yamlio.LocatedDict(data) if not isinstance(data, yamlio.LocatedDict) else data
    base = None
    if "base" in data:
        try:
            base = VEHICLES.get(data["base"])
        except ConfigError as exc:
            raise exc.located(file=text, line=data.line_of("base"), prefix="base") from None
        rest = yamlio.LocatedDict({k: v for k, v in data.items() if k != "base"})
        rest.file, rest.line, rest.lines = data.file, data.line, data.lines
        data = rest
    if "name" not in data:
        data = _with(data, "name", Path(text).stem)
    return build(VehicleParams, data, base=base)


def _with(d: yamlio.LocatedDict, key: str, value: Any) -> yamlio.LocatedDict:
    out = yamlio.LocatedDict(d)
    out.file, out.line, out.lines = d.file, d.line, dict(d.lines)
    out[key] = value
    return out
