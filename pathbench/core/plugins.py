"""User plugins: Python files or modules that register their own components.

A campaign may list ``plugins: [my_trackers.py]``; each is imported before the
campaign is validated and again in every worker, so a tracker registered there
(``@TRACKERS.register("mine")``) can be used like a built-in one. Plugin files
travel to workers as source text, so workers need no shared disk.
"""

from __future__ import annotations

import hashlib
import importlib
import sys
import types
from pathlib import Path

from pathbench.core.errors import ConfigError

#: (name, source) of a plugin: a module to import by name (source None) or a file's source.
PluginSource = tuple[str, str | None]


def read_plugin(spec: str, base_dir: Path | None = None) -> PluginSource:
    """Resolve a plugin spec (a ``.py`` path, relative to ``base_dir``, or a module name)."""
    if spec.endswith(".py"):
        p = Path(spec)
        if not p.is_absolute() and base_dir is not None and (base_dir / p).is_file():
            p = base_dir / p
        try:
            return str(p), p.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise ConfigError(f"plugin file not found: {spec}") from None
        except OSError as exc:
            raise ConfigError(f"cannot read plugin '{spec}': {exc.strerror}") from None
    return spec, None


def module_name(plugin: PluginSource) -> str:
    """The name of the module a plugin is imported as (a file's: from its stem and a digest
    of its source, so an edited file is another module)."""
    name, source = plugin
    if source is None:
        return name
    digest = hashlib.sha256(source.encode()).hexdigest()[:12]
    return f"pathbench_plugin_{Path(name).stem}_{digest}"


def load_plugin(plugin: PluginSource) -> None:
    """Import a plugin once per process (idempotent)."""
    name, source = plugin
    if source is None:
        try:
            importlib.import_module(name)
        except ImportError as exc:
            raise ConfigError(f"cannot import plugin module '{name}': {exc}") from None
        return
    mod_name = module_name(plugin)
    if mod_name in sys.modules:
        return
    module = types.ModuleType(mod_name)
    module.__file__ = name
    sys.modules[mod_name] = module
    try:
        exec(compile(source, name, "exec"), module.__dict__)
    except Exception as exc:
        del sys.modules[mod_name]
        if isinstance(exc, SyntaxError):  # its own line, and the message without the file
            raise ConfigError(
                f"plugin failed to load: SyntaxError: {exc.msg}", file=name, line=exc.lineno
            ) from None
        raise ConfigError(
            f"plugin failed to load: {type(exc).__name__}: {exc}",
            file=name,
            line=_line_in(exc, name),
        ) from None


def _line_in(exc: BaseException, file: str) -> int | None:
    """The line of ``file`` that raised ``exc`` (its innermost frame there)."""
    import traceback

    frames = [f for f in traceback.extract_tb(exc.__traceback__) if f.filename == file]
    return frames[-1].lineno if frames else None
