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

Sections run in ``order`` and are shown in ``shown_at`` (default: ``order``): a section
that reads what the others computed runs after them but may be shown before them (the
findings run last and are shown after the rankings).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pathbench.core.registry import Registry


@dataclass(frozen=True)
class Section:
    """A registered section: ``fn(ctx, doc)`` runs at position ``order`` (lower first);
    what it writes is shown at position ``shown_at``."""

    name: str
    order: float
    fn: Callable[[Any, Any], None]
    description: str
    shown_at: float


SECTIONS: Registry[Section] = Registry("report section")


def section(
    name: str, order: float, shown_at: float | None = None
) -> Callable[[Callable], Callable]:
    """Register the decorated ``fn(ctx, doc)`` as report section ``name``, run at
    ``order`` and shown at ``shown_at`` (default ``order``)."""

    def deco(fn: Callable[[Any, Any], None]) -> Callable:
        doc = (fn.__doc__ or name).strip().splitlines()[0]
        at = float(order if shown_at is None else shown_at)
        SECTIONS.register(name)(Section(name, float(order), fn, doc, at))
        return fn

    return deco


def ordered() -> list[Section]:
    """Every registered section, in report order."""
    return sorted((s for _, s in SECTIONS.items()), key=lambda s: (s.order, s.name))
