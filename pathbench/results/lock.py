"""One writer per results folder: the lock a run holds while it writes.

``<root>/.pathbench-lock`` holds who writes the folder (pid, host, since when, the
command) and is locked with ``flock`` while that process lives. The operating system
releases a ``flock`` when its process ends, however it ends (a kill, a crash, a power cut
of the process), so a lock file whose lock is free is *stale*: the next writer takes it
over and says so. A second writer while the first lives is refused in one line naming
the folder and the other run (:class:`FolderBusy`, exit 2), or waits for it (``wait``).

The lock is re-entrant within a process (a study holds its folder's lock while its
evaluation runs into the same folder). On a platform without ``fcntl`` (Windows) there
is no lock: two runs into one folder are then the user's to avoid.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from pathbench.core.errors import ConfigError, PathbenchWarning

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

LOCK_NAME = ".pathbench-lock"
#: how often a waiting run looks again [s]
POLL_S = 0.2

#: folders this process holds: resolved path → (open lock file, depth)
_HELD: dict[str, list[Any]] = {}


def _drop_held() -> None:
    """In a forked child: close the inherited lock files (the lock stays the parent's, and
    is released the moment the parent ends, not when its last worker does)."""
    for fd, _ in _HELD.values():
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_drop_held)


class FolderBusy(ConfigError):
    """Another live process writes the folder."""

    @classmethod
    def of(cls, root: Any, holder: dict[str, Any], hint: str | None = None) -> FolderBusy:
        """The one line naming the folder and the run that holds it."""
        return cls(
            f"{root} is being written by another run: {holder_text(holder)}",
            hint=hint
            or "wait for it to end (run and study take --wait to start when it "
            "does), or use another folder",
        )


def holder_text(info: dict[str, Any]) -> str:
    """``pid 123 on host h since 2026-…, running `pathbench run …``` of a lock's content."""
    text = f"pid {info.get('pid', '?')} on host {info.get('host', '?')}"
    if info.get("since"):
        text += f" since {info['since']}"
    if info.get("command"):
        text += f", running `{info['command']}`"
    return text


def read_holder(root: str | os.PathLike[str]) -> dict[str, Any] | None:
    """Who holds the folder's lock now (its content), or None if no live process does."""
    path = Path(root) / LOCK_NAME
    if fcntl is None or not path.is_file():
        return None
    key = str(Path(root).resolve())
    if key in _HELD:
        return _content(path)
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return _content(path) or {}
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def _content(path: Path) -> dict[str, Any]:
    """A lock file's content; ``{"pid": "?"}`` if it holds something unreadable."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return {}
    try:
        data = json.loads(text or "{}")
    except ValueError:
        data = None
    return data if isinstance(data, dict) else {"pid": "?", "host": "?"}


def _try_lock(path: Path) -> tuple[int | None, dict[str, Any]]:
    """Open and ``flock`` the lock file without blocking: ``(fd, previous content)`` if
    taken, ``(None, holder)`` if another process holds it."""
    assert fcntl is not None
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None, _content(path)
    except BaseException:
        os.close(fd)
        raise
    # the file may have been removed (its holder released it) between our open and our
    # flock: then we hold a lock on a file no one else sees; open the new one instead
    try:
        same = os.fstat(fd).st_ino == os.stat(path).st_ino
    except FileNotFoundError:
        same = False
    if not same:
        os.close(fd)
        return _try_lock(path)
    return fd, _content(path)


def _write_content(fd: int) -> None:
    from pathbench.results.store import now_iso

    info = {
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "since": now_iso(),
        "command": " ".join(["pathbench", *sys.argv[1:]])
        if Path(sys.argv[0]).name in ("pathbench", "__main__.py")
        else " ".join(sys.argv),
    }
    os.ftruncate(fd, 0)
    os.lseek(fd, 0, os.SEEK_SET)
    os.write(fd, (json.dumps(info) + "\n").encode())


@contextlib.contextmanager
def folder_lock(
    root: str | os.PathLike[str],
    *,
    wait: bool = False,
    on_wait: Callable[[dict[str, Any]], None] | None = None,
) -> Iterator[None]:
    """Hold the folder's lock inside (the folder must exist).

    Parameters
    ----------
    root
        The results folder.
    wait
        If another process holds it: wait until it is released, instead of refusing.
    on_wait
        Called once, with the holder's content, when the wait begins.

    Raises
    ------
    FolderBusy
        Another live process holds it, and ``wait`` is false.

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> with folder_lock(d):
    ...     read_holder(d)["pid"] == os.getpid()
    True
    >>> read_holder(d) is None
    True
    """
    key = str(Path(root).resolve())
    if fcntl is None:  # pragma: no cover - Windows: no lock
        yield
        return
    if key in _HELD:
        _HELD[key][1] += 1
        try:
            yield
        finally:
            _HELD[key][1] -= 1
        return
    path = Path(root) / LOCK_NAME
    told = False
    while True:
        fd, before = _try_lock(path)
        if fd is not None:
            break
        if not wait:
            raise FolderBusy.of(root, before)
        if not told and on_wait is not None:
            on_wait(before)
            told = True
        time.sleep(POLL_S)
    if before.get("pid") and before.get("pid") != os.getpid():
        warnings.warn(
            f"{root}: took over the lock of a run that is gone ({holder_text(before)}); "
            "its finished jobs are kept and the rest run now",
            PathbenchWarning,
            stacklevel=3,
        )
    _write_content(fd)
    _HELD[key] = [fd, 1]
    try:
        yield
    finally:
        _HELD[key][1] -= 1
        if _HELD[key][1] == 0:
            del _HELD[key]
            with contextlib.suppress(OSError):
                path.unlink()  # before the unlock: no one takes a file about to vanish
            os.close(fd)
