"""Registries of named components (trackers, speed controllers, courses, …).

Modelled on spaCy's registries::

    TRACKERS = Registry("tracker")

    @TRACKERS.register("stanley")
    class Stanley: ...

    TRACKERS.get("stanly")  # UnknownNameError: unknown tracker 'stanly' (did you mean 'stanley'?)
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Iterator
from typing import Any, ClassVar, Generic, TypeVar

from pathbench.core.errors import UnknownNameError

T = TypeVar("T")


def suggest(name: str, known: list[str] | tuple[str, ...]) -> str:
    """A did-you-mean hint for ``name`` among ``known`` (or the list of known names)."""
    close = difflib.get_close_matches(str(name), list(known), n=1, cutoff=0.6)
    if close:
        return f"did you mean '{close[0]}'?"
    if known:
        return "known: " + ", ".join(sorted(known))
    return "nothing is registered"


class Registry(Generic[T]):
    """A name → component mapping with helpful lookup errors.

    Parameters
    ----------
    kind
        What the registry holds, singular (used in error messages), e.g. ``"tracker"``.
    """

    #: every registry made, so that tests can snapshot and restore them all
    _instances: ClassVar[list[Registry[Any]]] = []

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._items: dict[str, T] = {}
        Registry._instances.append(self)

    @classmethod
    def instances(cls) -> list[Registry[Any]]:
        """Every registry (trackers, speed controllers, courses, metrics, …)."""
        return list(cls._instances)

    def snapshot(self) -> dict[str, T]:
        """The current entries (for :meth:`restore`)."""
        return dict(self._items)

    def restore(self, snapshot: dict[str, T]) -> None:
        """Put back the entries of a :meth:`snapshot`, forgetting later registrations."""
        self._items = dict(snapshot)

    def register(self, name: str) -> Callable[[T], T]:
        """Decorator registering its argument under ``name``."""

        def deco(obj: T) -> T:
            if name in self._items and self._items[name] is not obj:
                raise ValueError(f"{self.kind} '{name}' is registered twice")
            self._items[name] = obj
            try:
                obj.registry_name = name  # type: ignore[attr-defined]
            except (AttributeError, TypeError):
                pass
            return obj

        return deco

    def get(self, name: str) -> T:
        """The component registered as ``name``.

        Raises
        ------
        UnknownNameError
            If no component has that name; the message suggests the closest one.

        Examples
        --------
        >>> from pathbench.control.trackers import TRACKERS
        >>> TRACKERS.get("stanley").Params()
        Stanley.Params(k=2.5, k_soft=1.0, k_yaw=0.0)
        >>> TRACKERS.get("stanly")
        Traceback (most recent call last):
        ...
        pathbench.core.errors.UnknownNameError: unknown tracker 'stanly' (did you mean 'stanley'?)
        """
        try:
            return self._items[name]
        except (KeyError, TypeError):
            raise UnknownNameError(
                f"unknown {self.kind} '{name}'", hint=suggest(str(name), self.names())
            ) from None

    def names(self) -> list[str]:
        """Registered names, in registration order."""
        return list(self._items)

    def items(self) -> list[tuple[str, T]]:
        """(name, component) pairs in registration order."""
        return list(self._items.items())

    def __contains__(self, name: object) -> bool:
        try:
            return name in self._items
        except TypeError:  # an unhashable name (a list where a name belongs) is no entry
            return False

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)
