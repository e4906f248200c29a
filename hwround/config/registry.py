"""One registry pattern for every name a config or a command may use: baselines (``--policy``), drivers
(``drivers.policy``), observation layers (``observation.layers``) and algorithms (``algorithm.name``).

A :class:`Registry` maps a name to what it builds (a factory, a class, a layer) and keeps how the name is
written (its ``spec``, for help texts). Adding an extension is one ``register`` call; every lookup of a name
that is not registered raises :class:`NotRegistered`, whose message names the kind, where the name is used and
everything registered, so the CLI's help and errors list the same names the code knows.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import Generic, TypeVar

T = TypeVar("T")


class NotRegistered(KeyError, ValueError):
    """A name that no registry entry has (a KeyError for mapping code, a ValueError for a bad value)."""

    def __str__(self) -> str:
        return str(self.args[0])


class Registry(Mapping[str, T], Generic[T]):
    """Names of one kind of extension and what each stands for, in the order they were registered.

    :param kind: what the names are, for messages ("baseline", "driver").
    :param where: where a user writes one ("--policy", "drivers.policy").
    :param check_name: raises ValueError for a name this kind cannot have (default: any non-empty string).
    """

    def __init__(self, kind: str, where: str, check_name: Callable[[str], None] | None = None) -> None:
        self.kind, self.where = kind, where
        self._check_name = check_name
        self._items: dict[str, T] = {}
        self._specs: dict[str, str] = {}

    def register(self, name: str, item: T, spec: str | None = None) -> None:
        """Make ``name`` stand for ``item``; ``spec`` says how it is written (default: the bare name). A name
        registered again is replaced (an extension may override a built-in)."""
        if not isinstance(name, str) or not name:
            raise ValueError(f"{self.kind} name {name!r} is not allowed; allowed: a non-empty string")
        if self._check_name is not None:
            self._check_name(name)
        self._items[name] = item
        self._specs[name] = spec or name

    def unregister(self, name: str) -> None:
        """Forget ``name`` (a test's or a session's temporary extension)."""
        self[name]
        del self._items[name], self._specs[name]

    def __getitem__(self, name: str) -> T:
        try:
            return self._items[name]
        except (KeyError, TypeError):
            raise NotRegistered(
                f"{self.kind} {name!r} is not registered ({self.where}); allowed: {self.allowed()}"
            ) from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def spec(self, name: str) -> str:
        """How ``name`` is written (``gap:<seconds>``)."""
        self[name]
        return self._specs[name]

    def allowed(self) -> str:
        """Every registered name as it is written, for help texts and error messages."""
        return ", ".join(self._specs.values())
