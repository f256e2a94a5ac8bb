"""Courses: named reference paths.

A course is built by a registered *kind* (``straight``, ``lane_change``,
``circle``, ``sinusoid``, ``figure_eight``, ``u_turn``, ``stadium``, ``waypoints``) from its
parameters. Courses are found, in this order, as

1. a file path (``*.yaml`` with ``kind:`` and parameters, or ``*.csv`` with
   ``x,y`` columns),
2. a file ``<name>.yaml`` in a course directory (``$PATHBENCH_COURSES``,
   ``./courses``, and the ``courses/`` folder shipped beside the package),
3. a registered kind, with its default parameters.

Example ``courses/circle.yaml``::

    kind: circle
    description: two counter-clockwise laps of a 20 m radius circle
    radius: 20.0
    laps: 2.0
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any, Literal

import numpy as np

from pathbench.core import yamlio
from pathbench.core.config import ParamError, build, require
from pathbench.core.errors import ConfigError, UnknownNameError
from pathbench.core.registry import Registry, suggest
from pathbench.core.resources import data_folder
from pathbench.core.yamlio import where
from pathbench.model.path import Path, WaypointError
from pathbench.model.track_files import Track, read_track_csv

COURSES: Registry[Any] = Registry("course")


#: the built-in course files (package data ``pathbench.course_files``, the checkout's courses/)
PACKAGE_COURSES = data_folder("pathbench.course_files", "courses")


@dataclass(frozen=True, eq=False)
class Course:
    """A named reference path.

    Attributes
    ----------
    name : str
        Name (file stem or kind).
    kind : str
        The builder that made it.
    params : dataclass
        The builder's parameters.
    path : Path
        The geometry.
    description : str
        One line for listings.
    source : str | None
        File it was loaded from, if any.
    """

    name: str
    kind: str
    params: Any
    path: Path
    description: str = ""
    source: str | None = None

    @property
    def length(self) -> float:
        """Path length [m]."""
        return self.path.length


def _positive(p: Any, *names: str) -> None:
    require(p, positive=names)


def _dense(fx: Any, x_end: float, ds: float = 0.25) -> Path:
    """Spline path through samples of ``y = fx(x)`` every ``ds`` metres of x."""
    n = max(3, int(math.ceil(x_end / ds)) + 1)
    xs = np.linspace(0.0, x_end, n)
    return Path.from_waypoints(xs, fx(xs))


@COURSES.register("straight")
class Straight:
    """Straight line along +x (exact line segment)."""

    @dataclass(frozen=True)
    class Params:
        length: float = field(default=100.0, metadata={"doc": "length", "unit": "m"})

        def __post_init__(self) -> None:
            _positive(self, "length")

    @staticmethod
    def build(p: Params) -> Path:
        return Path.from_segments([("line", p.length)])


@COURSES.register("lane_change")
class LaneChange:
    """Single lane change: straight, a lateral shift, straight.

    The shift follows the cycloid ``y = A (ξ − sin(2πξ)/(2π))``, ``ξ = x'/D``, whose
    curvature is zero at both ends, so curvature is continuous along the course.
    Peak curvature ≈ ``2π A / D²``.
    """

    @dataclass(frozen=True)
    class Params:
        shift: float = field(default=3.5, metadata={"doc": "lateral shift, left +", "unit": "m"})
        transition: float = field(
            default=40.0, metadata={"doc": "length of the shift", "unit": "m"}
        )
        lead: float = field(default=30.0, metadata={"doc": "straight before", "unit": "m"})
        tail: float = field(default=50.0, metadata={"doc": "straight after", "unit": "m"})

        def __post_init__(self) -> None:
            _positive(self, "transition", "lead", "tail")
            if self.shift == 0:
                raise ParamError("shift", "must be non-zero")

    @staticmethod
    def build(p: Params) -> Path:
        a, d, x0 = p.shift, p.transition, p.lead

        def f(x: np.ndarray) -> np.ndarray:
            xi = np.clip((x - x0) / d, 0.0, 1.0)
            return a * (xi - np.sin(2.0 * np.pi * xi) / (2.0 * np.pi))

        return _dense(f, p.lead + p.transition + p.tail)


@COURSES.register("circle")
class Circle:
    """Circle of constant curvature, starting at the origin heading +x (exact arc)."""

    @dataclass(frozen=True)
    class Params:
        radius: float = field(default=20.0, metadata={"doc": "radius", "unit": "m"})
        laps: float = field(default=2.0, metadata={"doc": "number of laps", "unit": "-"})
        direction: Literal["left", "right"] = field(
            default="left", metadata={"doc": "left (counter-clockwise) or right", "unit": ""}
        )

        def __post_init__(self) -> None:
            _positive(self, "radius", "laps")

    @staticmethod
    def build(p: Params) -> Path:
        k = (1.0 if p.direction == "left" else -1.0) / p.radius
        return Path.from_segments([("arc", 2.0 * math.pi * p.radius * p.laps, k)])


@COURSES.register("sinusoid")
class Sinusoid:
    """Sine wave ``y = A sin(2π x / λ)``: curvature of both signs, peak ``A (2π/λ)²``."""

    @dataclass(frozen=True)
    class Params:
        amplitude: float = field(default=2.5, metadata={"doc": "amplitude", "unit": "m"})
        wavelength: float = field(default=50.0, metadata={"doc": "wavelength", "unit": "m"})
        periods: float = field(default=3.0, metadata={"doc": "number of periods", "unit": "-"})

        def __post_init__(self) -> None:
            _positive(self, "amplitude", "wavelength", "periods")

    @staticmethod
    def build(p: Params) -> Path:
        w = 2.0 * math.pi / p.wavelength
        return _dense(lambda x: p.amplitude * np.sin(w * x), p.wavelength * p.periods)


@COURSES.register("figure_eight")
class FigureEight:
    """Figure-eight: a left circle then a right circle, tangent at the origin (exact arcs)."""

    @dataclass(frozen=True)
    class Params:
        radius: float = field(default=15.0, metadata={"doc": "radius of each loop", "unit": "m"})

        def __post_init__(self) -> None:
            _positive(self, "radius")

    @staticmethod
    def build(p: Params) -> Path:
        c = 2.0 * math.pi * p.radius
        return Path.from_segments([("arc", c, 1.0 / p.radius), ("arc", c, -1.0 / p.radius)])


@COURSES.register("u_turn")
class UTurn:
    """U-turn: straight, a 180° left arc, straight back (exact line and arc)."""

    @dataclass(frozen=True)
    class Params:
        radius: float = field(default=12.0, metadata={"doc": "turn radius", "unit": "m"})
        lead: float = field(
            default=30.0, metadata={"doc": "straight before and after", "unit": "m"}
        )

        def __post_init__(self) -> None:
            _positive(self, "radius", "lead")

    @staticmethod
    def build(p: Params) -> Path:
        return Path.from_segments(
            [("line", p.lead), ("arc", math.pi * p.radius, 1.0 / p.radius), ("line", p.lead)]
        )


@COURSES.register("stadium")
class Stadium:
    """Closed stadium loop: straight, 180° left arc, straight back, 180° left arc
    (exact lines and arcs); ends where it started, for loop-closure tests."""

    @dataclass(frozen=True)
    class Params:
        straight: float = field(
            default=70.4, metadata={"doc": "length of each straight", "unit": "m"}
        )
        radius: float = field(default=15.0, metadata={"doc": "radius of the turns", "unit": "m"})
        laps: float = field(default=1.0, metadata={"doc": "number of laps (whole)", "unit": "-"})

        def __post_init__(self) -> None:
            _positive(self, "straight", "radius", "laps")
            if not float(self.laps).is_integer():
                raise ParamError("laps", f"must be a whole number, got {self.laps}")

    @staticmethod
    def build(p: Params) -> Path:
        lap = [("line", p.straight), ("arc", math.pi * p.radius, 1.0 / p.radius)] * 2
        return Path.from_segments(lap).repeat(int(p.laps))


@COURSES.register("waypoints")
class Waypoints:
    """Cubic spline through waypoints: a track CSV file (see :func:`read_track_csv`), or the
    points; optionally with track widths, closed, and driven for several laps."""

    @dataclass(frozen=True)
    class Params:
        file: str = field(default="", metadata={"doc": "track CSV file (x,y [m] columns, "
                                                "optional widths)", "unit": ""})  # fmt: skip
        points: tuple[tuple[float, ...], ...] = field(
            default=(),
            metadata={"doc": "waypoints [[x, y], ...] or [[x, y, w_right, w_left], ...] "
                      "instead of a file", "unit": "m"},
        )  # fmt: skip
        closed: bool | None = field(
            default=None,
            metadata={"doc": "join the end to the start with a periodic spline (default: "
                      "when the first and last points are within 1 cm)", "unit": ""},
        )  # fmt: skip
        laps: int = field(
            default=1, metadata={"doc": "laps of a closed track (whole)", "unit": "-"}
        )
        max_curvature: float = field(
            default=1.0, metadata={"doc": "largest |curvature| accepted; beyond it the "
                                   "points are taken to hold a glitch", "unit": "1/m"},
        )  # fmt: skip

        def __post_init__(self) -> None:
            if not self.file and not self.points:
                raise ParamError("file", "a waypoint course needs a CSV file or points")
            sizes = {len(p) for p in self.points}
            if not sizes <= {2, 4} or len(sizes) > 1:
                raise ParamError(
                    "points", "each point must be [x, y] or [x, y, w_right, w_left], all alike"
                )
            require(self, positive=("laps", "max_curvature"))
            if self.laps > 1 and self.closed is False:
                raise ParamError("laps", "an open course has one lap (set closed: true)")

    @staticmethod
    def build(p: Params) -> Path:
        if p.points:
            pts = np.asarray(p.points, dtype=float)
            track = Track(
                pts[:, 0],
                pts[:, 1],
                *((pts[:, 3], pts[:, 2]) if pts.shape[1] == 4 else (None, None)),
                None,
            )
        else:
            track = read_track_csv(p.file)
        widths = None if track.left is None else (track.left, track.right)
        try:
            path = Path.from_waypoints(
                track.x, track.y, closed=p.closed, widths=widths, max_curvature=p.max_curvature
            )
        except WaypointError as exc:
            if track.lines is None:
                raise ParamError("points", f"point {exc.index}: {exc.reason}") from None
            line = int(track.lines[min(exc.index, len(track.lines) - 1)])
            raise ConfigError(f"row {line}: {exc.reason}", file=p.file, line=line) from None
        except ValueError as exc:
            raise ConfigError(str(exc), file=p.file or None) from None
        if p.laps > 1:
            if not path.closed:
                raise ParamError(
                    "laps",
                    "only a closed track has laps (its first and last "
                    "points are not within 1 cm: set closed: true)",
                )
            path = path.repeat(p.laps)
        return path


# ------------------------------------------------------------------- lookup
def course_dirs() -> list[FsPath]:
    """Directories searched for ``<name>.yaml`` course files, in order."""
    dirs = [FsPath(d) for d in os.environ.get("PATHBENCH_COURSES", "").split(os.pathsep) if d]
    dirs += [FsPath.cwd() / "courses", PACKAGE_COURSES]
    out: list[FsPath] = []
    for d in dirs:
        if d.is_dir() and d.resolve() not in [o.resolve() for o in out]:
            out.append(d)
    return out


def course_spec(course: Course) -> dict[str, Any]:
    """The JSON-able description of a course that a job carries: ``name``, ``kind`` and
    ``params``, with a waypoint file's points inlined (so a worker needs no files)."""
    params = dataclasses.asdict(course.params)
    if course.kind == "waypoints" and params.get("file"):
        tr = read_track_csv(params["file"])
        cols = [tr.x, tr.y] + ([] if tr.left is None else [tr.right, tr.left])
        params = {
            **params,
            "file": "",
            "points": [[float(v) for v in row] for row in zip(*cols, strict=True)],
        }
    elif course.kind == "waypoints" and params.get("points"):  # the same form either way
        params["points"] = [[float(v) for v in pt] for pt in params["points"]]
    return {"name": course.name, "kind": course.kind, "params": params}


def course_names() -> list[str]:
    """Every course name that :func:`load_course` accepts without a path."""
    names = {p.stem for d in course_dirs() for p in d.glob("*.yaml")}
    names.update(COURSES.names())
    names.discard("waypoints")
    return sorted(names)


def _is_file_spec(spec: str) -> bool:
    return spec.endswith((".yaml", ".yml", ".csv")) or os.sep in spec or "/" in spec


def build_course(
    kind: str,
    params: dict[str, Any] | None = None,
    *,
    name: str | None = None,
    description: str = "",
    source: str | None = None,
    prefix: str = "",
) -> Course:
    """Build a course of a registered ``kind`` from a parameter mapping."""
    builder = COURSES.get(kind)
    p = build(builder.Params, params or {}, prefix=prefix)
    try:
        path = builder.build(p)
    except ParamError as exc:  # a rule between parameters, found while building
        file, line = where(params or {}, exc.field)
        dotted = f"{prefix}.{exc.field}" if prefix else exc.field
        raise ConfigError(exc.message, file=file or source, line=line, key=dotted) from None
    doc = description or (builder.__doc__ or "").strip().splitlines()[0]
    return Course(name or kind, kind, p, path, doc, source)


def load_course_file(file: str | os.PathLike[str]) -> Course:
    """Load a course from a ``.yaml`` (``kind:`` + parameters) or ``.csv`` file."""
    name = str(file)
    stem = FsPath(name).stem
    if name.endswith(".csv"):
        return build_course("waypoints", {"file": name}, name=stem, source=name)
    data = yamlio.load(name)
    if not isinstance(data, dict):
        raise ConfigError("a course file must be a mapping with a 'kind' key", file=name, line=1)
    if "kind" not in data:
        raise ConfigError(
            "missing 'kind'", file=name, line=1, hint="known: " + ", ".join(COURSES.names())
        )
    kind = data["kind"]
    if kind not in COURSES:
        raise ConfigError(
            f"unknown course kind '{kind}'",
            file=name,
            line=data.line_of("kind"),
            key="kind",
            hint=suggest(str(kind), COURSES.names()),
        )
    params = yamlio.LocatedDict(
        {k: v for k, v in data.items() if k not in ("kind", "description", "name")}
    )
    params.file, params.line, params.lines = data.file, data.line, data.lines
    if kind == "waypoints" and isinstance(params.get("file"), str):
        csv_path = FsPath(params["file"])
        if not csv_path.is_absolute():
            params["file"] = str(FsPath(name).parent / csv_path)
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise ConfigError(
            "expected a string", file=name, line=data.line_of("description"), key="description"
        )
    return build_course(
        kind, params, name=str(data.get("name", stem)), description=desc, source=name
    )


def load_course(spec: str | os.PathLike[str] | Course) -> Course:
    """A course by file path, by name in a course directory, or by kind (see module doc).

    Examples
    --------
    The built-in circle: radius 20 m (curvature 0.05 1/m), two laps. A point 0.5 m left of
    its start projects onto s = 0 with a cross-track error of +0.5 m (positive left):

    >>> from pathbench.model.courses import load_course
    >>> c = load_course("circle")
    >>> c.kind, round(c.length, 1)
    ('circle', 251.3)
    >>> p = c.path.project(0.0, 0.5, 0.0)
    >>> p.s, p.cte, p.curvature
    (0.0, 0.5, 0.05)

    Raises
    ------
    ConfigError
        Unknown name (with did-you-mean and the known names), bad file or parameter.
    """
    if isinstance(spec, Course):
        return spec
    text = str(spec)
    if _is_file_spec(text):
        return load_course_file(text)
    for d in course_dirs():
        f = d / f"{text}.yaml"
        if f.is_file():
            return load_course_file(f)
    if text in COURSES and text != "waypoints":
        return build_course(text)
    raise UnknownNameError(f"unknown course '{text}'", hint=suggest(text, course_names()))
