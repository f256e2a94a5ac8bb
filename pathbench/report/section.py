"""Report sections: each is a function of the report's data that writes its own figures,
tables and findings. ``build_report`` runs them in order.

Add one by writing a file (in ``pathbench/report/sections/`` or a campaign plugin)::

    from pathbench.report.section import section

    @section("my_figure", order=55)
    def my_figure(ctx, doc):
        \"\"\"One line saying what it shows.\"\"\"
        doc.figure("my_figure", make_figure(ctx.best), "caption")
        ctx.findings.append("- what the numbers say")

``ctx`` is a :class:`~pathbench.report.context.Context`, ``doc`` a
:class:`~pathbench.report.document.Document`. A section with nothing to show writes
nothing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pathbench.registry import Registry


@dataclass(frozen=True)
class Section:
    """A registered section: ``fn(ctx, doc)`` runs at position ``order`` (lower first)."""

    name: str
    order: float
    fn: Callable[[Any, Any], None]
    description: str


SECTIONS: Registry[Section] = Registry("report section")


def section(name: str, order: float) -> Callable[[Callable], Callable]:
    """Register the decorated ``fn(ctx, doc)`` as report section ``name``."""

    def deco(fn: Callable[[Any, Any], None]) -> Callable:
        doc = (fn.__doc__ or name).strip().splitlines()[0]
        SECTIONS.register(name)(Section(name, float(order), fn, doc))
        return fn

    return deco


def ordered() -> list[Section]:
    """Every registered section, in report order."""
    return sorted((s for _, s in SECTIONS.items()), key=lambda s: (s.order, s.name))
