"""Reading campaign files: the built-in campaigns by name, ``include:`` chains merged key by
key, located copies of mappings, and the plain form of a campaign as run."""

from __future__ import annotations

import os
from pathlib import Path as FsPath
from typing import Any

from pathbench.core import yamlio
from pathbench.core.errors import ConfigError, UnknownNameError
from pathbench.core.registry import suggest
from pathbench.core.resources import data_folder
from pathbench.core.yamlio import LocatedDict, error

#: sections an including file merges key by key into the included one's
MERGED_KEYS = ("sim", "noise", "plant", "sensors", "road", "speed_controller", "study")

#: the built-in campaigns (package data ``pathbench.campaign_data``, the checkout's campaigns/)
PACKAGE_CAMPAIGNS = data_folder("pathbench.campaign_data", "campaigns")


def campaign_names() -> list[str]:
    """The names of the built-in campaigns (and studies), sorted: the stems of the
    ``*.yaml`` files of :data:`PACKAGE_CAMPAIGNS` (not those of its claims/ and fragments/)."""
    return sorted(p.stem for p in PACKAGE_CAMPAIGNS.glob("*.yaml"))


def campaign_file(spec: str | FsPath) -> FsPath:
    """The file of a campaign given as a path or as the name of a built-in campaign.

    A path always wins: ``spec`` is the built-in campaign of that name only when no file
    ``spec`` exists and it looks like a name (no folder, no ``.yaml``).

    Raises
    ------
    ConfigError
        A name that is neither a file nor a built-in campaign (with a did-you-mean), or a
        path that does not exist (hinting at the built-in campaign of its stem, if any).
    """
    path = FsPath(spec)
    if path.is_file():
        return path
    text = str(spec)
    names = campaign_names()
    if text.endswith((".yaml", ".yml")) or "/" in text or os.sep in text:
        hint = f"did you mean the built-in campaign '{path.stem}'?" if path.stem in names else None
        raise ConfigError("file not found", file=text, hint=hint)
    if text in names:
        return PACKAGE_CAMPAIGNS / f"{text}.yaml"
    raise UnknownNameError(
        f"no campaign file or built-in campaign named '{text}'", hint=suggest(text, names)
    )


def located(src: Any, values: dict[str, Any]) -> LocatedDict:
    """``values`` as a mapping that reports its keys at ``src``'s file and lines."""
    out = LocatedDict(values)
    out.file = getattr(src, "file", None)
    out.line = getattr(src, "line", None)
    out.lines = dict(getattr(src, "lines", {}))
    return out


def load_with_includes(path: FsPath, stack: list[FsPath] | None = None) -> LocatedDict:
    """A campaign file with its ``include:`` files merged under it (this file wins)."""
    stack = stack or []
    raw = yamlio.load(path)
    if not isinstance(raw, LocatedDict):
        raise error(
            "a campaign must be a mapping of keys (name, courses, …)", file=str(path), line=1
        )
    inc = raw.get("include")
    if inc is None:
        return raw
    incs = inc if isinstance(inc, list) else [inc]
    if not incs:
        raise error("expected a file name or a list of them, got []", raw, "include", key="include")
    merged: LocatedDict | None = None
    for i, item in enumerate(incs):
        node, name = (inc, i) if isinstance(inc, list) else (raw, "include")
        if not isinstance(item, str):
            raise error(f"expected a file name, got {item!r}", node, name, key="include")
        target = (path.parent / item).resolve()
        if target in stack or target == path.resolve():
            raise error(f"include cycle through {item}", node, name, key="include")
        if not target.is_file():
            raise error(f"included file not found: {item}", node, name, key="include")
        base = load_with_includes(target, [*stack, path.resolve()])
        merged = base if merged is None else merge(merged, base)
    assert merged is not None
    own = located(raw, {k: v for k, v in raw.items() if k != "include"})
    return merge(merged, own)


def merge(base: LocatedDict, over: LocatedDict) -> LocatedDict:
    """``over`` on top of ``base``; the sections of :data:`MERGED_KEYS` (and a vehicle
    mapping) merge key by key."""
    out = located(base, dict(base))
    for k, v in over.items():
        mergeable = k in MERGED_KEYS or (k == "vehicle" and isinstance(v, dict))
        if mergeable and isinstance(v, dict) and isinstance(base.get(k), dict):
            m = located(base[k], dict(base[k]))
            for kk, vv in v.items():
                m[kk] = vv
                m.lines[kk] = v.line_of(kk) or 0
            m.file = getattr(v, "file", m.file)
            out[k] = m
        else:
            out[k] = v
        out.lines[k] = over.line_of(k) or 0
    out.file = over.file
    return out


def plain(obj: Any) -> Any:
    """Plain dicts and lists (for the resolved campaign written beside the results)."""
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [plain(v) for v in obj]
    return obj


def builtin_campaigns() -> list[tuple[str, bool, str]]:
    """``(name, is_study, description)`` of every built-in campaign (:func:`campaign_names`),
    the description on one line."""
    out = []
    for name in campaign_names():
        raw = yamlio.load(PACKAGE_CAMPAIGNS / f"{name}.yaml")
        study = isinstance(raw, dict) and "study" in raw
        desc = raw.get("description", "") if isinstance(raw, dict) else ""
        out.append((name, study, " ".join(str(desc).split())))
    return out
