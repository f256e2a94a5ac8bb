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

from pathbench import yamlio
from pathbench.config import ParamError, build, require
from pathbench.errors import ConfigError, UnknownNameError
from pathbench.path import Path
from pathbench.registry import Registry, suggest

COURSES: Registry[Any] = Registry("course")


def _package_courses() -> FsPath:
    """The built-in course files: package data ``pathbench.course_files`` when installed
    (a wheel or an editable install), else the checkout's ``courses/`` folder."""
    try:
        from importlib.resources import files

        return FsPath(str(files("pathbench.course_files")))
    except ModuleNotFoundError:  # a source checkout on PYTHONPATH, not installed
        return FsPath(__file__).resolve().parent.parent / "courses"


PACKAGE_COURSES = _package_courses()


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
        length: float = field(default=100.0, metadata={"doc": "length [m]"})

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
        shift: float = field(default=3.5, metadata={"doc": "lateral shift, left + [m]"})
        transition: float = field(default=40.0, metadata={"doc": "length of the shift [m]"})
        lead: float = field(default=30.0, metadata={"doc": "straight before [m]"})
        tail: float = field(default=50.0, metadata={"doc": "straight after [m]"})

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
        radius: float = field(default=20.0, metadata={"doc": "radius [m]"})
        laps: float = field(default=2.0, metadata={"doc": "number of laps"})
        direction: Literal["left", "right"] = field(
            default="left", metadata={"doc": "left (counter-clockwise) or right"}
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
        amplitude: float = field(default=2.5, metadata={"doc": "amplitude [m]"})
        wavelength: float = field(default=50.0, metadata={"doc": "wavelength [m]"})
        periods: float = field(default=3.0, metadata={"doc": "number of periods"})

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
        radius: float = field(default=15.0, metadata={"doc": "radius of each loop [m]"})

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
        radius: float = field(default=12.0, metadata={"doc": "turn radius [m]"})
        lead: float = field(default=30.0, metadata={"doc": "straight before and after [m]"})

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
        straight: float = field(default=70.4, metadata={"doc": "length of each straight [m]"})
        radius: float = field(default=15.0, metadata={"doc": "radius of the turns [m]"})
        laps: float = field(default=1.0, metadata={"doc": "number of laps (whole)"})

        def __post_init__(self) -> None:
            _positive(self, "straight", "radius", "laps")
            if not float(self.laps).is_integer():
                raise ParamError("laps", f"must be a whole number, got {self.laps}")

    @staticmethod
    def build(p: Params) -> Path:
        lap = [("line", p.straight), ("arc", math.pi * p.radius, 1.0 / p.radius)] * 2
        return Path.from_segments(lap * int(p.laps))


@COURSES.register("waypoints")
class Waypoints:
    """Cubic spline through waypoints: a CSV file with ``x,y`` columns [m], or the points."""

    @dataclass(frozen=True)
    class Params:
        file: str = field(default="", metadata={"doc": "CSV file with x,y columns"})
        points: tuple[tuple[float, ...], ...] = field(
            default=(), metadata={"doc": "waypoints [[x, y], ...] instead of a file"}
        )
        closed: bool = field(default=False, metadata={"doc": "join the end to the start"})

        def __post_init__(self) -> None:
            if not self.file and not self.points:
                raise ParamError("file", "a waypoint course needs a CSV file or points")
            if any(len(p) != 2 for p in self.points):
                raise ParamError("points", "each point must be [x, y]")

    @staticmethod
    def build(p: Params) -> Path:
        if p.points:
            pts = np.asarray(p.points, dtype=float)
            xs, ys = pts[:, 0], pts[:, 1]
        else:
            xs, ys = read_waypoints_csv(p.file)
        try:
            return Path.from_waypoints(xs, ys, closed=p.closed or None)
        except ValueError as exc:
            raise ConfigError(str(exc), file=p.file or None) from None


def read_waypoints_csv(file: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """Read ``x,y`` columns [m] from a CSV file (header row required, at least 3 points).

    Published track files are read as they are: the header may be a comment line
    (``# x_m,y_m,w_tr_right_m,w_tr_left_m``) and the columns may carry the unit suffix
    ``_m``; other columns (track widths) are ignored here.

    Raises
    ------
    ConfigError
        Missing file or columns, a non-numeric or non-finite value (naming the
        row), or fewer than 3 points.
    """
    from pathbench.csvio import read_columns

    cols = read_columns(file, ("x", "y"), what="waypoint", min_rows=3,
                        units={"x": "m", "y": "m"})  # fmt: skip
    x, y = cols["x"], cols["y"]
    same = np.nonzero(np.hypot(np.diff(x), np.diff(y)) < 1e-9)[0]
    if len(same):
        line = int(cols["_line"][same[0] + 1])
        raise ConfigError(f"row {line}: the same point as the row before (a duplicate "
                          "waypoint)", file=str(file), line=line, hint="remove it")  # fmt: skip
    return x, y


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
        xs, ys = read_waypoints_csv(params["file"])
        params = {
            "file": "",
            "points": [[float(x), float(y)] for x, y in zip(xs, ys, strict=True)],
            "closed": params["closed"],
        }
    elif course.kind == "waypoints" and params.get("points"):  # the same form either way
        params["points"] = [[float(x), float(y)] for x, y in params["points"]]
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
    path = builder.build(p)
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
