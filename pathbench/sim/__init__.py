"""One run: its settings, its full description (RunSpec), the closed loop, the trace, the
metrics.
"""
