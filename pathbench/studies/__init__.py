"""Above the runner: gain grids, the equal-budget optimiser, studies, verdicts, claims,
scoring, the demo.
"""
