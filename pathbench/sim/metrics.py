"""Metrics of one run: every metric declared once, with unit and description.

Add a metric by writing one function::

    @metric("rms_cte", unit="m", description="RMS cross-track error of the CG")
    def _rms_cte(tr: Trace, ctx: MetricContext) -> float: ...

It then appears in every metrics table and ``pathbench list metrics``. A metric
that does not apply to a run (e.g. steady-state error on a sinusoid) is NaN.
"""

from __future__ import annotations

from typing import Any

from pathbench.model.path import Path

# the declarations, in their order (it is the order of the columns of metrics.parquet)
from pathbench.sim import metrics_lateral, metrics_speed  # noqa: F401
from pathbench.sim.metric_base import (
    GROUPS,
    METRICS,
    Metric,
    MetricContext,
    metric,
    names_in,
    settled_after,
)
from pathbench.sim.metrics_lateral import (
    count_reversals,
    iso2631_wd,
    lane_edges,
    recovery_of,
    steady_state_mask,
    uniform,
    weighted_rms,
)
from pathbench.sim.metrics_speed import overshoot_of, rise_time_of
from pathbench.sim.trace import Trace

__all__ = [
    "GROUPS",
    "METRICS",
    "Metric",
    "MetricContext",
    "compute",
    "count_reversals",
    "iso2631_wd",
    "lane_edges",
    "metric",
    "names_in",
    "overshoot_of",
    "recovery_of",
    "rise_time_of",
    "settled_after",
    "steady_state_mask",
    "uniform",
    "weighted_rms",
]


def compute(trace: Trace, path: Path, **context: Any) -> dict[str, float]:
    """Every declared metric of ``trace`` on ``path``.

    Parameters
    ----------
    trace
        The run.
    path
        The course geometry.
    **context
        Overrides of :class:`MetricContext` fields (``settle_band``, ``ss_fraction``).

    Returns
    -------
    dict
        ``metric name -> value`` in declaration order.
    """
    ctx = MetricContext(path, **context)
    return {name: m.fn(trace, ctx) for name, m in METRICS.items()}
