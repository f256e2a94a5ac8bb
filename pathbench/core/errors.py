"""Errors and exit codes.

Every error a user can cause by bad input is a :class:`ConfigError`: it knows the
file, the line and the dotted key path it is about, and renders as one line such
as ``campaigns/x.yaml:12: trackers.stanley.k: expected a number, got 'fast'``.
The CLI prints that line and exits with :data:`EXIT_BAD_INPUT`.

A fault of the machine (a full disk, a folder it may not write: :func:`is_machine_fault`)
is never a job's outcome: the run stops with a :class:`MachineError` (exit
:data:`EXIT_MACHINE`) naming the path, what is saved and how to go on.
"""

from __future__ import annotations

import errno
import os
import shutil

EXIT_OK = 0
#: a file ``pathbench status`` found damaged
EXIT_DAMAGED = 1
EXIT_BAD_INPUT = 2
EXIT_JOBS_FAILED = 3
#: the machine stopped a run (a full disk, a folder it may no longer write, a disk error)
EXIT_MACHINE = 4

#: errors of the machine, not of a job or of the input: no space or quota, a read-only or
#: forbidden file, an I/O error, no file handles left
MACHINE_ERRNOS = frozenset(
    getattr(errno, n)
    for n in ("ENOSPC", "EDQUOT", "EROFS", "EACCES", "EPERM", "EIO", "EMFILE", "ENFILE")
    if hasattr(errno, n)
)


class PathbenchError(Exception):
    """Base class of every error pathbench raises on purpose."""

    exit_code = EXIT_BAD_INPUT


class ConfigError(PathbenchError, ValueError):
    """Bad input: a wrong key, value, name or file.

    Parameters
    ----------
    message
        What is wrong, without location (e.g. ``"expected a number, got 'fast'"``).
    file
        The file the input came from, if any.
    line
        1-based line number in ``file``, if known.
    key
        Dotted key path of the offending entry (e.g. ``"trackers.stanley.k"``).
    hint
        A suggestion, rendered after the message (e.g. ``"did you mean 'k_soft'?"``).
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        line: int | None = None,
        key: str | None = None,
        hint: str | None = None,
    ) -> None:
        self.message = message
        self.file = file
        self.line = line
        self.key = key
        self.hint = hint
        super().__init__(self.render())

    def render(self) -> str:
        """The one-line rendering: ``file:line: key: message (hint)``."""
        parts = []
        if self.file:
            parts.append(f"{self.file}:{self.line}" if self.line else str(self.file))
        if self.key:
            parts.append(self.key)
        text = ": ".join([*parts, self.message])
        if self.hint:
            text += f" ({self.hint})"
        # one line whatever the input held (a key or a value with a line break in it)
        return text.replace("\r", "\\r").replace("\n", "\\n")

    def located(
        self, *, file: str | None = None, line: int | None = None, prefix: str | None = None
    ) -> ConfigError:
        """A copy with location filled in where it is still missing.

        ``prefix`` is prepended to the key path (``prefix.key``).
        """
        key = self.key
        if prefix:
            key = f"{prefix}.{key}" if key else prefix
        return ConfigError(
            self.message,
            file=self.file or file,
            line=self.line or line,
            key=key,
            hint=self.hint,
        )

    def __str__(self) -> str:
        return self.render()


class UnknownNameError(ConfigError):
    """A name that is not in a registry (tracker, course, vehicle, …)."""


class JobError(PathbenchError):
    """A job could not run (raised inside a worker, recorded as ``failed``)."""

    exit_code = EXIT_JOBS_FAILED


class MachineError(PathbenchError):
    """The machine stopped the work (see :func:`is_machine_fault`): not a job's fault and not
    bad input. Its one line names the path, the free space where that is the matter, and
    what is saved.

    Parameters
    ----------
    fault
        The machine's error.
    where
        Which process met it (``"worker 123 on host h"``), if not this one.
    """

    exit_code = EXIT_MACHINE

    def __init__(self, fault: OSError, where: str = "", saved: str = "") -> None:
        self.fault, self.where, self.saved = fault, where, saved
        text = describe_fault(fault) + (f", in {where}" if where else "")
        super().__init__(text + (f"; {saved}" if saved else ""))


class PathbenchWarning(UserWarning):
    """A notice the user should read (a stale lock taken over, a damaged file set aside);
    the CLI prints it as one line, ``pathbench: warning: …``."""


def is_machine_fault(exc: BaseException) -> bool:
    """Whether ``exc`` is an error of the machine (an ``OSError`` whose errno is in
    :data:`MACHINE_ERRNOS`) rather than of a job or of the input.

    >>> is_machine_fault(OSError(errno.ENOSPC, "No space left on device"))
    True
    >>> is_machine_fault(FileNotFoundError(errno.ENOENT, "No such file", "x.yaml"))
    False
    """
    return isinstance(exc, OSError) and exc.errno in MACHINE_ERRNOS


def free_space(path: str | os.PathLike[str] | None) -> str:
    """The free space of the file system holding ``path`` (its nearest existing folder), as
    text (``"1.2 MB free"``), or empty if it cannot be told."""
    if not path:
        return ""
    p = os.path.abspath(os.fspath(path))
    while p and not os.path.isdir(p):
        p = os.path.dirname(p)
    try:
        free = shutil.disk_usage(p).free
    except OSError:
        return ""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if free < 1000 or unit == "TB":
            return f"{free:.0f} {unit} free" if unit == "B" else f"{free:.1f} {unit} free"
        free /= 1000.0
    return ""


def describe_fault(exc: OSError) -> str:
    """``<path>: <what> (<free space>)`` of a machine fault, for one line."""
    what = (exc.strerror or str(exc)).split("Detail:")[-1].strip()
    what = what.replace(f"[errno {exc.errno}] ", "")
    where = exc.filename
    space = free_space(where) if exc.errno in (errno.ENOSPC, getattr(errno, "EDQUOT", -1)) else ""
    text = f"{where}: {what}" if where else what
    # now: after the failed write's temporary file was removed
    return f"{text} ({space} now)" if space else text
