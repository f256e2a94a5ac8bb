"""Errors and exit codes.

Every error a user can cause by bad input is a :class:`ConfigError`: it knows the
file, the line and the dotted key path it is about, and renders as one line such
as ``campaigns/x.yaml:12: trackers.stanley.k: expected a number, got 'fast'``.
The CLI prints that line and exits with :data:`EXIT_BAD_INPUT`.
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_JOBS_FAILED = 3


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
        return text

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
