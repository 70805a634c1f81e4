"""Name -> object registries that fail with the list of valid names, and the one check of
the options a command or factory takes."""

from __future__ import annotations

import inspect
from collections.abc import Callable, Iterator
from typing import Any, Generic, TypeVar

from seededgrasp.errors import SeededGraspError

T = TypeVar("T")


class OptionError(SeededGraspError):
    """An option (keyword argument) that a factory does not take."""


def check_options(fn: Callable[..., Any], options: dict[str, Any], positional: int = 0) -> None:
    """Raise :class:`OptionError` naming the first of ``options`` that ``fn`` does not take
    (``fn``'s signature says, past its first ``positional`` parameters, which the caller
    passes by position; one taking ``**kwargs`` takes every option)."""
    params = list(inspect.signature(fn).parameters.values())
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return
    takes = [
        p.name for p in params[positional:] if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    ]
    for name in options:
        if name not in takes:
            raise OptionError(
                f"{fn.__qualname__}() got an unexpected keyword argument {name!r} "
                f"(it takes: {', '.join(takes) or 'no options'})"
            )


class Registry(Generic[T]):
    """A mapping from names to factories; unknown names raise a helpful error.

    ``get(name, *args, **options)`` is ``factory(*args, **options)``, with the options
    checked against the factory's signature first (:func:`check_options`)."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._items: dict[str, Callable[..., T]] = {}

    def register(self, name: str, factory: Callable[..., T]) -> None:
        if name in self._items:
            raise ValueError(f"{self.kind} {name!r} is registered twice")
        self._items[name] = factory

    def names(self) -> list[str]:
        return sorted(self._items)

    def get(self, name: str, /, *args: Any, **options: Any) -> T:
        if name not in self._items:
            raise SeededGraspError(
                f"unknown {self.kind} {name!r}; valid names: {', '.join(self.names()) or '(none)'}"
            )
        factory = self._items[name]
        check_options(factory, options, len(args))
        return factory(*args, **options)

    def __contains__(self, name: object) -> bool:
        return name in self._items

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())
