"""One small generic registry for domains, recognizers and suites.

Entries are registered either as objects (with the :meth:`Registry.register`
decorator) or as lazy ``"module:attr"`` strings, so that heavy modules (torch,
MuJoCo) load only when an entry is used. Duplicate names are an error; a
missing name gets a did-you-mean message.
"""

from __future__ import annotations

import difflib
import importlib
import os
import sys
import warnings
from collections.abc import Callable, Iterable, Iterator
from typing import Generic, TypeVar

T = TypeVar("T")

__all__ = ["Registry", "add_entry_points", "did_you_mean", "load_target"]


def did_you_mean(name: str, choices: Iterable[str]) -> str:
    """``" Did you mean 'alpha'?"`` for the choices close to ``name``, else ``""``."""
    close = difflib.get_close_matches(name, list(choices), n=3, cutoff=0.5)
    return f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""


def _import_module(module_name: str) -> object:
    """Import a module, also from the working directory when nothing else has it.

    ``python -m`` and ``python -c`` search the working directory, but a console
    script such as ``gdgr-bench`` does not, so ``gdgr-bench run --recognizer
    my_recognizer:Mine`` beside ``my_recognizer.py`` would not find it. The
    directory is *appended* to ``sys.path``, so it never shadows an installed
    module, and only once the target's own top-level module is what is missing
    (an import error inside the user's module is reported as it is). Spawned
    worker processes inherit ``sys.path``.
    """
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        cwd = os.getcwd()
        if exc.name != module_name.partition(".")[0] or "" in sys.path or cwd in sys.path:
            raise
        sys.path.append(cwd)
        try:
            return importlib.import_module(module_name)
        except ModuleNotFoundError as again:
            if again.name == exc.name:  # not in the working directory either
                sys.path.remove(cwd)
                raise exc from None
            raise


def load_target(target: str) -> object:
    """Import ``"package.module:attr"`` (``attr`` may be dotted) and return it.

    The module may also be a file of the working directory
    (``my_recognizer:Mine`` for ``./my_recognizer.py``), as under ``python -m``.

    Raises:
        ValueError: If the text has no ``:`` or the module/attribute is missing.
    """
    module_name, sep, attr = target.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"{target!r} is not an import path of the form 'module:attr'")
    if module_name.startswith(".") or "/" in module_name or "\\" in module_name:
        stem = module_name.replace("\\", "/").rsplit("/", 1)[-1].removesuffix(".py")
        raise ValueError(
            f"{target!r} names a file path; name the module as Python imports it "
            f"('{stem or 'my_module'}:{attr}' for ./{stem or 'my_module'}.py)"
        )
    try:
        obj: object = _import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"cannot import module {module_name!r} from {target!r}: {exc}") from exc
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ValueError(f"module {module_name!r} has no attribute {attr!r}") from None
    return obj


class Registry(Generic[T]):
    """A name -> entry mapping with lazy import targets.

    Args:
        kind: What the registry holds (``"recognizer"``), used in messages.
    """

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, T | str] = {}

    def add(self, name: str, entry: T | str) -> None:
        """Register ``entry`` (an object or a lazy ``"module:attr"``) as ``name``.

        Raises:
            ValueError: If ``name`` is already registered.
        """
        if name in self._entries:
            raise ValueError(f"{self.kind} {name!r} is already registered")
        self._entries[name] = entry

    def replace(self, name: str, entry: T | str) -> None:
        """Register ``entry`` as ``name`` in place of what it held (or afresh)."""
        self._entries[name] = entry

    def register(self, name: str) -> Callable[[T], T]:
        """Decorator form of :meth:`add`."""

        def decorator(entry: T) -> T:
            self.add(name, entry)
            return entry

        return decorator

    def get(self, name: str) -> T:
        """Return the entry named ``name``, importing it if it is lazy.

        Raises:
            KeyError: If no entry has that name; the message lists the closest
                names and every valid one.
        """
        if name not in self._entries:
            raise KeyError(self.unknown_message(name))
        entry = self._entries[name]
        if isinstance(entry, str):
            entry = load_target(entry)  # type: ignore[assignment]
            self._entries[name] = entry
        return entry  # type: ignore[return-value]

    def unknown_message(self, name: str) -> str:
        """The error text for a missing ``name``: did-you-mean plus valid names."""
        valid = ", ".join(sorted(self._entries))
        hint = did_you_mean(name, self._entries)
        return f"unknown {self.kind} {name!r}.{hint} Valid {self.kind}s: {valid}"

    def names(self) -> list[str]:
        """All registered names, sorted."""
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self._entries)


def add_entry_points(
    group: str, registry: Registry[T], refuse: Callable[[str], str | None]
) -> None:
    """Add to ``registry`` the entries installed packages declare in the entry-point ``group``.

    Each is added as its lazy ``"module:attr"`` (imported when first used).
    One already registered, or one ``refuse(name)`` gives a reason for, is
    skipped with a warning saying why.
    """
    from importlib.metadata import entry_points

    for entry in entry_points(group=group):
        why = "is already registered" if entry.name in registry else refuse(entry.name)
        if why is None:
            registry.add(entry.name, entry.value)
            continue
        warnings.warn(
            f"the {registry.kind} {entry.name!r} of the entry point {entry.value!r} {why}; "
            "the entry point is ignored",
            stacklevel=3,
        )
