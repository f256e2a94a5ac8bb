"""The commands' help: each command's short help whole, and its examples.

Typer takes a command's short help (the list in ``pathbench --help``) from its docstring and
click cuts it to the terminal's width with "..."; :class:`HelpedTyper` gives the first line
of the docstring, whole, so that line is a sentence of its own. Every command's ``--help``
ends with the examples of :data:`EXAMPLES` (tests/test_cli.py checks that each command has
some and that every option they use is one of the command's).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import typer

_F = TypeVar("_F", bound=Callable[..., Any])

#: the metavar of a repeatable KEY=VALUE option
KV = "KEY=VALUE"

#: the examples each command's help ends with, by command ("" the app, "vehicle" its group)
EXAMPLES: dict[str, tuple[str, ...]] = {
    "": ("pathbench run campaigns/smoke.yaml --out results/smoke",
         "pathbench report results/smoke", "pathbench COMMAND --help"),
    "simulate": (
        "pathbench simulate --course lane_change --speed-kmh 35 --tracker lqr --plot run.png",
        "pathbench simulate -c circle -v 20 -t stanley --set k=2 --sim initial_offset=0.5 "
        "--estimator ekf --sensor gnss_hz=1 --out trace.parquet"),
    "score": ("pathbench score drive.csv --course lane_change --speed-kmh 20 --plot drive.png",
              "pathbench score trace.parquet --course lane_change --speed-kmh 20 "
              "--results results/smoke --label my-car"),
    "run": ("pathbench run campaigns/smoke.yaml --out results/smoke",
            "pathbench run campaigns/paper.yaml -j 2 --only tracker=stanley"),
    "validate": ("pathbench validate campaigns/smoke.yaml",
                 "pathbench validate campaigns/compare.yaml"),
    "report": ("pathbench report results/smoke",
               "pathbench report results/compare-smoke --format md"),
    "tune": ("pathbench tune campaigns/smoke.yaml --tracker stanley --sweep k=1:4:4 "
             "--out results/smoke-tune",
             "pathbench tune campaigns/smoke.yaml --tracker stanley --budget 10 "
             "--out results/smoke-de"),
    "study": ("pathbench study campaigns/compare_smoke.yaml --out results/compare-smoke",),
    "evaluate": ("pathbench evaluate my_tracker.py",
                 "pathbench evaluate my_bench/pure_pursuit_ff.py --suite my_bench/tiny_suite.yaml",
                 "pathbench evaluate my_tracker.py --suite quick --tracker mine -j 4"),
    "identify": ("pathbench identify --out results/identify-square",
                 "pathbench identify --input square,sine --out results/identify-both",
                 "pathbench identify --csv drive.csv --vehicle e2o"),
    "match": ("pathbench match campaigns/longitudinal.yaml --reference adaptive_pid "
              "--budget 20",),
    "analyze": ("pathbench analyze stanley --speed-kmh 10:50:5 "
                "--sweep extra_steer_delay=0:0.2:5 --check",
                "pathbench analyze pure_pursuit --set k=0.5 --speed-kmh 20"),
    "list": ("pathbench list trackers", "pathbench list metrics"),
    "demo": ("pathbench demo --courses lane_change --speeds-kmh 35",),
    "init": ("pathbench init my_bench", "pathbench init my_bench --force"),
    "numerics": ("pathbench numerics --describe",
                 "env $(pathbench numerics) dask worker tcp://HOST:8786 --nthreads 1"),
    "vehicle": ("pathbench vehicle show e2o",),
    "vehicle show": ("pathbench vehicle show e2o", "pathbench vehicle show my_car.yaml"),
    "vehicle step-steer": ("pathbench vehicle step-steer e2o --speed-kmh 50 --steer-deg 1 "
                           "--duration 10 --ideal-steer --out ss.parquet",),
}  # fmt: skip


def examples(command: str) -> str | None:
    """The help epilog of ``command`` (as in :data:`EXAMPLES`): its examples, one a line,
    printed as written (click's ``\\b`` keeps them from being rewrapped); None if it has
    none."""
    lines = EXAMPLES.get(command)
    return "\b\nExamples:\n" + "\n".join(f"  {c}" for c in lines) if lines else None


class HelpedTyper(typer.Typer):
    """A typer app (``group``: its name under the root, "" the root) whose commands' short
    help is the first line of their docstring, whole, and whose help and every command's
    ends with its examples."""

    def __init__(self, *args: Any, group: str = "", **kwargs: Any) -> None:
        kwargs.setdefault("epilog", examples(group))
        super().__init__(*args, **kwargs)
        self.group = group

    def command(self, name: str | None = None, **kwargs: Any) -> Callable[[_F], _F]:
        """Register a command (as :meth:`typer.Typer.command`), with its short help and
        examples."""

        def register(f: _F) -> _F:
            lines = (f.__doc__ or "").strip().splitlines()
            full = " ".join(p for p in (self.group, name or f.__name__.replace("_", "-")) if p)
            kwargs.setdefault("short_help", lines[0] if lines else None)
            kwargs.setdefault("epilog", examples(full))
            return typer.Typer.command(self, name, **kwargs)(f)

        return register
