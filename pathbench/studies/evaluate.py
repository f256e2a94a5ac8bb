"""``pathbench evaluate``: a user's tracker tuned and tested by a suite's protocol and ranked
against the suite's built-in trackers.

Three steps, each an ordinary resumable study (:mod:`pathbench.studies.study_run`):

1. **The plugin.** The file is loaded as every plugin is (:mod:`pathbench.core.plugins`);
   the tracker it registers must declare search ranges for its gains (``tune`` metadata of
   its ``Params`` fields): a suite tunes every tracker within its own declared bounds,
   with the same optimiser, budget, replicates and objective.
2. **The built-ins.** The suite's study of its built-in trackers, in the user's cache
   (:func:`pathbench.studies.suites.cache_folder`), computed on first use and reused while
   the suite and pathbench's code are the same (``suite.json`` in the folder says it is
   complete and what made it).
3. **The plugin's study.** The same study with the plugin's tracker as its only
   contestant, into the output folder; a rerun resumes, and an edited plugin reruns its
   jobs (the records carry the plugin's digest: :func:`pathbench.results.store.run_digest`).

The score card (:mod:`pathbench.studies.scorecard`) then judges every held-out cell with
the one tie rule over both folders' rows.
"""

from __future__ import annotations

import ast
import hashlib
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any

from pathbench.core.errors import ConfigError, PathbenchWarning
from pathbench.core.registry import suggest
from pathbench.studies.suites import Suite, cache_folder, plugin_study

#: the tune metadata a plugin's Params field needs, as the refusal shows it
TUNE_EXAMPLE = 'k: float = field(default=1.0, metadata={"tune": (0.1, 10.0, "log")})'


@dataclass(frozen=True)
class Plugin:
    """A plugin file and the tracker of it that is scored."""

    file: FsPath
    tracker: str
    #: sha256 of the file's source (16 hex): two cards of the same plugin agree on it
    digest: str
    #: the line of the tracker's class in the file
    line: int


@dataclass
class Evaluation:
    """What :func:`evaluate` did: the suite, the plugin, the two study folders (the
    built-ins' in the cache, the plugin's), whether the built-ins were reused, and the wall
    time of each step [s]."""

    suite: Suite
    plugin: Plugin
    builtins: FsPath
    out: FsPath
    reused: bool
    builtins_info: dict[str, Any] = field(default_factory=dict)
    stages: dict[str, float] = field(default_factory=dict)
    exit_code: int = 0


def plugin_tracker(file: str | FsPath, tracker: str | None, suite: Suite) -> Plugin:
    """Load ``file`` and pick the tracker it registers (``tracker``: which, if several).

    Raises
    ------
    ConfigError
        The file is missing or fails to load; it registers no tracker, not ``tracker``,
        several (and none was chosen), one named like a built-in of the suite, or one whose
        ``Params`` declares no search range (located at its class, naming what to add).
    """
    from pathbench.control.trackers import TRACKERS
    from pathbench.core.plugins import load_plugin, module_name, read_plugin

    if not str(file).endswith(".py"):  # read_plugin would take it for a module's name
        raise ConfigError(
            f"plugin file not a Python file: {file}",
            key="PLUGIN",
            hint="give the .py file that registers your tracker",
        )
    src = read_plugin(str(file))  # a missing or unreadable file: its own one line
    load_plugin(src)
    source = src[1] or ""
    name = str(file)
    mod = module_name(src)
    mine = [n for n, cls in TRACKERS.items() if cls.__module__ == mod]
    if not mine:
        raise ConfigError(
            "registers no tracker",
            file=name,
            line=1,
            hint='decorate a Tracker subclass with @TRACKERS.register("my_tracker")',
        )
    if tracker is None and len(mine) > 1:
        raise ConfigError(
            f"registers {len(mine)} trackers ({', '.join(mine)})",
            file=name,
            key="--tracker",
            hint="choose one with --tracker NAME",
        )
    if tracker is not None and tracker not in mine:
        raise ConfigError(
            f"no tracker '{tracker}' in this file",
            file=name,
            key="--tracker",
            hint=suggest(tracker, mine) or f"it registers {', '.join(mine)}",
        )
    chosen = tracker or mine[0]
    cls = TRACKERS.get(chosen)
    line, params_line = _class_lines(source, cls.__name__)
    if chosen in suite.study.trackers:
        raise ConfigError(
            f"tracker '{chosen}' has the name of a built-in of suite {suite.version}",
            file=name,
            line=line,
            hint="register it under a name of its own",
        )
    _require_bounds(chosen, cls, name, params_line or line)
    digest = hashlib.sha256(source.encode()).hexdigest()[:16]
    return Plugin(FsPath(name), chosen, digest, line)


def _class_lines(source: str, cls_name: str) -> tuple[int, int | None]:
    """The line of class ``cls_name`` in ``source`` and of its ``Params`` (None: none)."""
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return 1, None
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef) and node.name == cls_name:
            for inner in node.body:
                if isinstance(inner, ast.ClassDef) and inner.name == "Params":
                    return node.lineno, inner.lineno
            return node.lineno, None
    return 1, None


def _require_bounds(tracker: str, cls: type, file: str, line: int) -> None:
    """Refuse a tracker whose gains have no declared search range."""
    import dataclasses

    from pathbench.core.config import tunable

    params = getattr(cls, "Params", None)
    if params is None or not dataclasses.is_dataclass(params):
        raise ConfigError(
            f"tracker '{tracker}' has no Params dataclass: the suite tunes a tracker's gains "
            "within the bounds its Params declares",
            file=file,
            line=line,
            key=f"{tracker}.Params",
            hint=f"give it a frozen dataclass Params with a field such as {TUNE_EXAMPLE}",
        )
    if not tunable(params):
        fields = [f.name for f in dataclasses.fields(params)]
        raise ConfigError(
            f"tracker '{tracker}' declares no search range for its gains"
            + (f" ({', '.join(fields)})" if fields else "")
            + ": the suite tunes every tracker within the bounds its Params declares",
            file=file,
            line=line,
            key=f"{tracker}.Params",
            hint=f'add metadata={{"tune": (low, high)}} (or (low, high, "log")) to each gain '
            f"to tune, e.g. {TUNE_EXAMPLE}",
        )


def builtins_results(
    suite: Suite,
    run_kwargs: dict[str, Any],
    on_stage: Callable[[str], None] | None = None,
    cache: FsPath | None = None,
    **study_kwargs: Any,
) -> tuple[FsPath, bool, dict[str, Any]]:
    """The suite's built-ins' study folder for this code: reused when its ``suite.json``
    says it is complete (and its study.json and metrics.parquet are there), else run (or
    resumed: only what is missing runs) there now. Returns the folder, whether it
    was reused, and its ``suite.json``."""
    from pathbench.results.files import write_json
    from pathbench.results.store import code_digest, now_iso
    from pathbench.studies.study_run import run_study

    folder = cache_folder(suite, cache)
    marker = folder / "suite.json"
    info = _read_json(marker)
    code = code_digest()
    whole = all((folder / f).is_file() for f in ("study.json", "metrics.parquet"))
    same = (info.get("digest"), info.get("jobs_digest"), info.get("code")) == (
        suite.digest,
        suite.jobs_digest,
        code,
    )
    if same and whole and not run_kwargs.get("rerun_failed"):
        if on_stage:
            on_stage(
                f"the built-ins of {suite.version}: taken from the cache {folder} "
                f"(computed {info.get('finished')} by code {code})"
            )
        if info.get("exit_code"):
            warnings.warn(
                f"{folder}: some of the built-ins' jobs failed when it was computed (exit "
                f"code {info['exit_code']}): they count as lost runs; --rerun-failed runs "
                "them again",
                PathbenchWarning,
                stacklevel=2,
            )
        return folder, True, info
    if on_stage:
        on_stage(
            f"the built-ins of {suite.version} for this code ({code}): not in the cache yet, "
            f"tuning and testing {len(suite.study.trackers)} trackers once into {folder}"
        )
    t0 = time.perf_counter()
    res = run_study(
        suite.study, folder, on_stage=on_stage, **run_kwargs, **_waiting(folder, study_kwargs)
    )
    from pathbench import __version__

    info = {
        "suite": suite.version,
        "digest": suite.digest,
        "jobs_digest": suite.jobs_digest,
        "code": code,
        "pathbench": __version__,
        "finished": now_iso(),
        "wall_s": time.perf_counter() - t0,
        "trackers": list(suite.study.trackers),
        "exit_code": res.evaluation.exit_code if res.evaluation else 0,
    }
    write_json(marker, info)
    return folder, False, info


def claim_out(
    out: FsPath, plugin: Plugin, suite: Suite, force: bool = False, cache: FsPath | None = None
) -> None:
    """Make ``out`` the folder of this plugin's evaluation (``evaluate.json`` says whose),
    refusing one that holds other results (a campaign's, another tracker's evaluation, the
    built-ins' cache) unless ``force``: the plugin's study would replace them."""
    from pathbench.results.files import write_json
    from pathbench.studies.suites import cache_root

    here, root = out.resolve(), (cache or cache_root()).resolve()
    if here == root or root in here.parents:
        raise ConfigError(
            f"{out}: inside the built-ins' cache", key="--out", hint="choose another folder"
        )
    mine = _read_json(out / "evaluate.json")
    if out.is_dir() and any(out.iterdir()) and mine.get("tracker") != plugin.tracker and not force:
        whose = f"the evaluation of '{mine['tracker']}'" if mine.get("tracker") else "other results"
        raise ConfigError(
            f"{out}: holds {whose}; the evaluation of '{plugin.tracker}' would replace them",
            key="--out",
            hint=f"choose another folder (default results/evaluate/{plugin.tracker}), or give "
            "--force",
        )
    out.mkdir(parents=True, exist_ok=True)
    write_json(
        out / "evaluate.json",
        {"tracker": plugin.tracker, "plugin": str(plugin.file), "suite": suite.version},
    )


def _waiting(folder: FsPath, study_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The study's callbacks, waiting for another run that writes ``folder`` (two
    evaluations at once share the cache: the second waits for the first's built-ins);
    ``on_wait`` in ``study_kwargs`` is a factory: folder → what to tell."""
    kw = dict(study_kwargs)
    factory = kw.pop("on_wait", None)
    return {**kw, "wait": True, "on_wait": factory(folder) if factory else None}


def _read_json(path: FsPath) -> dict[str, Any]:
    import json

    try:
        out = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return out if isinstance(out, dict) else {}


def evaluate(
    plugin: Plugin,
    suite: Suite,
    out: FsPath,
    *,
    on_stage: Callable[[str], None] | None = None,
    cache: FsPath | None = None,
    study_kwargs: dict[str, Any] | None = None,
    **run_kwargs: Any,
) -> Evaluation:
    """Score ``plugin`` on ``suite``: the built-ins (cached), then the plugin's study into
    ``out``. ``run_kwargs``: executor, workers, address (as :func:`run_study`);
    ``study_kwargs``: its ``progress`` and ``on_generation`` callbacks, and ``on_wait``: a
    function of a folder that returns what to call when another run holds it."""
    from pathbench.studies.study_run import run_study

    study_kwargs = study_kwargs or {}
    t0 = time.perf_counter()
    folder, reused, info = builtins_results(suite, run_kwargs, on_stage, cache, **study_kwargs)
    t1 = time.perf_counter()
    study = plugin_study(suite, plugin.file, plugin.tracker)
    if on_stage:
        on_stage(f"{plugin.tracker}: tuned and tested by {suite.version}'s protocol → {out}")
    res = run_study(study, out, on_stage=on_stage, **run_kwargs, **_waiting(out, study_kwargs))
    t2 = time.perf_counter()
    stages = {"built-ins": t1 - t0, "plugin": t2 - t1}
    code = res.evaluation.exit_code if res.evaluation else 0
    return Evaluation(suite, plugin, folder, FsPath(out), reused, info, stages, code)
