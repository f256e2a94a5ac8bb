"""YAML loading that remembers where every key came from.

Only PyYAML's safe constructors are used. Mappings load as :class:`LocatedDict`
and sequences as :class:`LocatedList`; both carry ``file``, ``line`` (of the node
itself) and ``lines`` (line of each key or item), so that validation errors can
name ``file:line: key``.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from pathbench.core.errors import ConfigError


class LocatedDict(dict):
    """A dict that knows the file and line of itself and of each key."""

    file: str | None = None
    line: int | None = None

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.lines: dict[Any, int] = {}

    def line_of(self, key: Any) -> int | None:
        """Line of ``key`` (falls back to the mapping's own line)."""
        return self.lines.get(key, self.line)


class LocatedList(list):
    """A list that knows the file and line of itself and of each item."""

    file: str | None = None
    line: int | None = None

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.lines: list[int] = []

    def line_of(self, index: int) -> int | None:
        """Line of item ``index`` (falls back to the list's own line)."""
        return self.lines[index] if 0 <= index < len(self.lines) else self.line


class _Loader(yaml.SafeLoader):
    pass


# YAML 1.1 (PyYAML) reads a float only with a dot: ``3e-4`` and ``1e3`` would be
# strings. YAML 1.2's core schema, like Python's float(), accepts them; so do we.
# (Quoted scalars are never resolved implicitly, so ``"3e-4"`` stays a string.)
_FLOAT_12 = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))


def _construct_mapping(loader: _Loader, node: yaml.MappingNode) -> LocatedDict:
    out = LocatedDict()
    out.file = loader.name
    out.line = node.start_mark.line + 1
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        if key in out:
            raise ConfigError(
                f"duplicate key '{key}'", file=loader.name, line=key_node.start_mark.line + 1
            )
        out[key] = loader.construct_object(value_node, deep=True)
        out.lines[key] = key_node.start_mark.line + 1
    return out


def _construct_sequence(loader: _Loader, node: yaml.SequenceNode) -> LocatedList:
    out = LocatedList()
    out.file = loader.name
    out.line = node.start_mark.line + 1
    for child in node.value:
        out.append(loader.construct_object(child, deep=True))
        out.lines.append(child.start_mark.line + 1)
    return out


def _construct_str(loader: _Loader, node: yaml.ScalarNode) -> str:
    text = loader.construct_yaml_str(node)
    if "\x00" in text:  # an escaped "\0": no name, path or label holds one
        raise ConfigError(
            "a NUL character (\\0) in a text value", file=loader.name, line=node.start_mark.line + 1
        )
    return text


_Loader.add_constructor("tag:yaml.org,2002:str", _construct_str)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)


def loads(text: str, file: str | None = None) -> Any:
    """Parse YAML text.

    Every YAML error — reader (control characters), scanner, parser, composer,
    constructor — becomes one :class:`ConfigError` naming the file and line.
    """
    loader = None
    try:
        loader = _Loader(text)  # the reader checks for unprintable characters here
        loader.name = file  # type: ignore[assignment]
        return loader.get_single_data()
    except ConfigError:
        raise
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1
        col = exc.position - (text.rfind("\n", 0, exc.position) + 1) + 1
        raise ConfigError(
            f"invalid YAML: unacceptable character #x{exc.character:04x} at column {col}",
            file=file,
            line=line,
            hint="control characters are not allowed; is this a text file?",
        ) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else None
        what = ": ".join(str(p) for p in (exc.context, exc.problem) if p) or str(exc)
        raise ConfigError(f"invalid YAML: {what}", file=file, line=line) from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"invalid YAML: {exc}".splitlines()[0], file=file) from None
    finally:
        if loader is not None:
            loader.dispose()


def scalar(text: str) -> Any:
    """Parse one command-line value (``3``, ``1e-3``, ``true``, ``[1, 2]``) as YAML does
    in a campaign file; text that is not valid YAML stays a string."""
    try:
        return loads(text)
    except ConfigError:
        return text


def load(path: str | Path) -> Any:
    """Read and parse a YAML file (see :func:`loads`)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError("file not found", file=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read file: {exc}", file=str(path)) from None
    return loads(text, file=str(path))


def where(obj: Any, key: Any = None) -> tuple[str | None, int | None]:
    """(file, line) of ``obj`` or of ``obj[key]`` if ``obj`` is located."""
    file = getattr(obj, "file", None)
    if key is not None and hasattr(obj, "line_of"):
        return file, obj.line_of(key)
    return file, getattr(obj, "line", None)


def error(
    message: str,
    node: Any = None,
    name: Any = None,
    *,
    key: str | None = None,
    hint: str | None = None,
    file: str | None = None,
    line: int | None = None,
) -> ConfigError:
    """The one way to report bad input found in a loaded YAML node: a
    :class:`ConfigError` located at ``node`` (or at its entry ``name``), falling back
    to ``file`` and ``line`` where the node does not know its own."""
    f, ln = where(node, name) if node is not None else (None, None)
    return ConfigError(message, file=f or file, line=ln or line, key=key, hint=hint)
