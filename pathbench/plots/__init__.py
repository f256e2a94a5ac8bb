"""Figures: pure functions of data (fn(..., ax=None) -> Figure)."""
