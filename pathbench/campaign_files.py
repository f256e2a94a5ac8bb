"""Reading campaign files: ``include:`` chains merged key by key, located copies of
mappings, and the plain form of a campaign as run."""

from __future__ import annotations

from pathlib import Path as FsPath
from typing import Any

from pathbench import yamlio
from pathbench.yamlio import LocatedDict, error

#: sections an including file merges key by key into the included one's
MERGED_KEYS = ("sim", "noise", "plant", "sensors", "road", "speed_controller")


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
        raise error("a campaign must be a mapping of keys (name, courses, …)", file=str(path),
                    line=1)  # fmt: skip
    inc = raw.get("include")
    if inc is None:
        return raw
    incs = inc if isinstance(inc, list) else [inc]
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
