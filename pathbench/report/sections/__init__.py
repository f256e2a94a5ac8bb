"""The built-in report sections (each module registers one; see :mod:`..section`)."""

from pathbench.report.sections import (  # noqa: F401  (registration)
    claims,
    compute_time,
    driven_paths,
    failures,
    findings,
    gain_findings,
    identification,
    linear_analysis,
    long_drives,
    longitudinal,
    metric_tables,
    overview,
    paper_figures,
    ranking,
    robustness,
    study,
    variants,
    verdict_robustness,
)
