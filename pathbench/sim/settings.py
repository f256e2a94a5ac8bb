"""Settings of one closed-loop run: :class:`SimSettings` (SI units)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Literal

from pathbench.core.config import ParamError, whole_steps

#: the two kinds of run: start on the path, or start off it
SCENARIOS = ("tracking", "recovery")


def scenario_of(initial_offset: float, initial_heading: float) -> str:
    """The scenario of a start ``initial_offset`` [m] and ``initial_heading`` [rad] off the
    path: ``tracking`` when both are zero, else ``recovery``."""
    return "recovery" if initial_offset != 0.0 or initial_heading != 0.0 else "tracking"


@dataclass(frozen=True)
class SimSettings:
    """Settings of one closed-loop run (SI units)."""

    dt: float = field(default=0.01, metadata={"doc": "integration step", "unit": "s"})
    control_hz: float = field(
        default=50.0, metadata={"doc": "control (and record) rate", "unit": "Hz"}
    )
    max_time_s: float | None = field(
        default=None,
        metadata={"doc": "simulated time limit; default 2x the nominal time + 20 s", "unit": "s"},
    )
    divergence_cte: float = field(
        default=5.0, metadata={"doc": "|cte| that ends a run", "unit": "m"}
    )
    start: Literal["rolling", "standing"] = field(
        default="rolling", metadata={"doc": "rolling: start at the reference speed", "unit": ""}
    )
    initial_offset: float = field(
        default=0.0, metadata={"doc": "initial lateral offset", "unit": "m"}
    )
    initial_heading: float = field(
        default=0.0, metadata={"doc": "initial heading relative to the path", "unit": "rad"}
    )
    model: Literal["dynamic", "kinematic", "commonroad_st", "commonroad_std", "commonroad_mb"] = (
        field(
            default="dynamic",
            metadata={
                "doc": "the simulated car's model: pathbench's bicycle (dynamic, kinematic) "
                "or CommonRoad's single track, single track with Pacejka tyres and wheel "
                "spin, or multi-body model (pathbench.model.vehicle.commonroad)",
                "unit": "",
            },
        )
    )
    ideal_steer: bool = field(
        default=False, metadata={"doc": "steering follows the command at once", "unit": ""}
    )
    duration_s: float | None = field(
        default=None,
        metadata={"doc": "end the run (ok) at this time; None = at the course end", "unit": "s"},
    )
    commonroad_vehicle: int = field(
        default=2,
        metadata={
            "doc": "the CommonRoad vehicle a commonroad_* model simulates (1 Ford Escort, "
            "2 BMW 320i, 3 VW Vanagon)",
            "unit": "-",
        },
    )

    def __post_init__(self) -> None:
        if not self.dt > 0:
            raise ParamError("dt", f"must be > 0, got {self.dt}")
        if not self.control_hz > 0:
            raise ParamError("control_hz", f"must be > 0, got {self.control_hz}")
        whole_steps("control_hz", self.control_hz, self.dt)
        if self.duration_s is not None and not self.duration_s > 0:
            raise ParamError("duration_s", f"must be > 0, got {self.duration_s}")
        if self.max_time_s is not None and not self.max_time_s > 0:
            raise ParamError("max_time_s", f"must be > 0, got {self.max_time_s}")
        if not self.divergence_cte > 0:
            raise ParamError("divergence_cte", f"must be > 0, got {self.divergence_cte}")
        if self.commonroad_vehicle not in (1, 2, 3):
            raise ParamError(
                "commonroad_vehicle", f"must be 1, 2 or 3, got {self.commonroad_vehicle}"
            )

    @property
    def commonroad(self) -> bool:
        """Whether the simulated car is one of CommonRoad's models."""
        return self.model.startswith("commonroad_")

    def to_spec(self) -> dict[str, Any]:
        """The fields for a job spec: ``commonroad_vehicle`` only with a CommonRoad model, so
        that the ids of the jobs from before it existed do not change."""
        out = dataclasses.asdict(self)
        if not self.commonroad:
            del out["commonroad_vehicle"]
        return out

    @property
    def scenario(self) -> str:
        """``tracking`` (the run starts on the path, on its heading) or ``recovery``
        (it starts off the path: an initial offset or heading error)."""
        return scenario_of(self.initial_offset, self.initial_heading)

    @property
    def steps_per_control(self) -> int:
        """Simulation steps per control period."""
        return whole_steps("control_hz", self.control_hz, self.dt)
