"""Recognizers: the Protocol, the registry, the checker and the floor/ceiling baselines.

>>> from gdgr_bench.recognizers import make_recognizer, check_recognizer
>>> rec = make_recognizer("proximity", {"temperature": 0.5})
>>> check_recognizer(lambda: make_recognizer("proximity"), "gdgr/minigrid-tiny-v0")

Registry entries are lazy ``"module:attr"`` targets (the reference baselines
import torch only when used). Constructors take ``config=None, seed=0``; a
user's class may take either, both or neither (:func:`construct`).
"""

from __future__ import annotations

import collections.abc
import copy
import dataclasses
import inspect
import json
import math
import types
import typing
from typing import Any

from gdgr_bench.recognizers.checker import RecognizerCheckError, check_recognizer
from gdgr_bench.recognizers.protocol import REQUIRED_METHODS, Recognizer, RecognizerView
from gdgr_bench.registry import Registry, did_you_mean, load_target

__all__ = [
    "RECOGNIZERS",
    "REQUIRED_METHODS",
    "Recognizer",
    "RecognizerCheckError",
    "RecognizerView",
    "check_recognizer",
    "construct",
    "make_recognizer",
    "registered_target",
    "over_preset",
    "parse_overrides",
    "training_preset",
]

RECOGNIZERS: Registry[Any] = Registry("recognizer")
RECOGNIZERS.add("uniform", "gdgr_bench.recognizers.floors:UniformRecognizer")
RECOGNIZERS.add("proximity", "gdgr_bench.recognizers.floors:ProximityRecognizer")
RECOGNIZERS.add("oracle", "gdgr_bench.recognizers.oracle:OracleRecognizer")
RECOGNIZERS.add("graql", "gdgr_bench.baselines.graql:GRAQLRecognizer")
RECOGNIZERS.add("rg", "gdgr_bench.baselines.rg:RamirezGeffnerRecognizer")
RECOGNIZERS.add("draco", "gdgr_bench.baselines.draco:DracoRecognizer")
RECOGNIZERS.add("gc-aura", "gdgr_bench.baselines.gc_aura:GCAuraRecognizer")
RECOGNIZERS.add("meta-aura", "gdgr_bench.baselines.meta_aura:MetaAuraRecognizer")

#: Registry recognizers whose configs have per-family training presets.
_PRESET_RECOGNIZERS = ("draco", "gc-aura", "meta-aura")


def training_preset(name: str, family: str) -> dict[str, Any]:
    """Config overrides a registry recognizer trains with on ``family``: its training preset.

    The deep-RL baselines' presets for the package's families
    (:func:`gdgr_bench.baselines.deep_common.training_preset`: PointMaze reward
    shaping, MiniGrid DRACO exploring starts, ...); for any other family, what
    its domain class declares (:attr:`~gdgr_bench.domains.Domain.training_presets`);
    ``{}`` where neither says, and for a ``"module:attr"`` path, without
    importing the deep-RL stack.

    Raises:
        KeyError: For a name that is neither registered nor a ``"module:attr"``
            path, or a family that is not a domain family (each with
            did-you-mean and the valid names): a misspelt name would otherwise
            read as "no preset" and train from the config's defaults.
    """
    from gdgr_bench.domains import BUILTIN_FAMILIES, DOMAINS, domain_class, domain_families

    if name not in RECOGNIZERS and ":" not in name:
        raise KeyError(RECOGNIZERS.unknown_message(name))
    if family not in domain_families():
        raise KeyError(DOMAINS.unknown_message(family))
    if family not in BUILTIN_FAMILIES:
        # A copy, nested configs too: a caller may change it, the class keeps its own.
        return copy.deepcopy(dict(domain_class(family).training_presets.get(name, {})))
    if name not in _PRESET_RECOGNIZERS:
        return {}
    from gdgr_bench.baselines.deep_common import training_preset as deep_preset

    return deep_preset(name, family)


def over_preset(preset: dict[str, Any], overrides: dict[str, Any] | None) -> dict[str, Any]:
    """``overrides`` over a training preset.

    Where the preset sets a nested config (DRACO's ``trpo``; a dataclass, or
    a dict of its fields as a family's own ``training_presets`` give it), an
    override of it given as a dict or a JSON object changes only the fields it
    names: ``trpo='{"batch_episodes": 20}'`` keeps the preset's discount and
    entropy bonus. Any other override replaces the preset's value.
    """
    merged = dict(preset)
    for key, value in (overrides or {}).items():
        nested = preset.get(key)
        if dataclasses.is_dataclass(nested) and isinstance(value, (str, dict)):
            value = _coerce(value, type(nested), nested, key)
        elif isinstance(nested, dict) and isinstance(value, (str, dict)):
            value = {**nested, **(_json_object(value, key) if isinstance(value, str) else value)}
        merged[key] = value
    return merged


def registered_target(meta: Any) -> Any | None:
    """The registered recognizer a results file's ``recognizer`` block ran, or None.

    It ran one when its name is registered and its target is that name: a
    class of a user's under a registered name is not the registered one.
    """
    if not isinstance(meta, dict) or not isinstance(meta.get("name"), str):
        return None
    name = meta["name"]
    if name not in RECOGNIZERS or meta.get("target", name) != name:
        return None
    return RECOGNIZERS.get(name)


def _resolve(name_or_path: str) -> Any:
    if name_or_path in RECOGNIZERS:
        return RECOGNIZERS.get(name_or_path)
    if ":" in name_or_path:
        return load_target(name_or_path)
    raise KeyError(RECOGNIZERS.unknown_message(name_or_path))


def _json_object(value: str, name: str) -> dict[str, Any]:
    """``value`` read as a JSON object, or a ValueError naming the config field."""
    try:
        parsed = json.loads(value)
    except json.JSONDecodeError:
        parsed = None
    if not isinstance(parsed, dict):
        raise ValueError(
            f"config field {name!r} expects a JSON object such as '{{\"key\": 1}}', got {value!r}"
        )
    return parsed


def _field_kind(annotation: Any, default: Any) -> tuple[Any, bool, bool]:
    """``(kind, optional, hinted)``: the type a field's value is coerced to.

    ``Optional[X]`` is ``X`` with None allowed; a ``Literal`` stands as it is
    (None allowed where it lists None). A hint that is no plain type (``Any``,
    ``float | int``) or none at all (the config's hints could not be
    resolved) gives way to the default's type, and ``hinted`` is then false:
    a JSON value is checked against a type the config declared, never one
    guessed from its default.
    """
    optional = default is None
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        optional = optional or len(args) < len(typing.get_args(annotation))
        annotation = args[0] if len(args) == 1 else None
        origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return annotation, optional or None in typing.get_args(annotation), True
    plain = annotation in (bool, int, float, str, tuple, list) or origin in (
        tuple,
        list,
        collections.abc.Sequence,
    )
    if plain:
        return annotation, optional, True
    guessed = type(default) if isinstance(default, bool | int | float | tuple | list) else None
    return guessed, optional, False


def _coerce(value: Any, annotation: Any, default: Any, name: str) -> Any:
    """Turn a CLI string or a JSON value into the field's type.

    A string becomes a bool, int, float, one of a ``Literal``'s values, a
    tuple or list (comma-separated), or None for an Optional field. A JSON
    value (a results file's, or inside a nested JSON object) is checked
    against the declared type: an integral float becomes an int, and a number
    for a flag, a fraction for an int, or a scalar for a sequence is refused.
    None is left to the config's own checks.

    A dict for a field whose default is a dataclass (a nested config, as a
    results file records it) rebuilds that dataclass from the default, and
    so does a JSON object given as a string (``trpo='{"batch_episodes":
    20}'`` on the command line). A string for a dict field
    (``meta_overrides='{"entropy_coeff": 0.5}'``) is read as a JSON object.
    """
    if isinstance(value, str) and dataclasses.is_dataclass(default):
        value = _json_object(value, name)
    if isinstance(value, dict) and dataclasses.is_dataclass(default):
        return _apply_overrides(default, value, f"config field {name!r}")
    if isinstance(value, str) and isinstance(default, dict):
        return _json_object(value, name)
    kind, optional, hinted = _field_kind(annotation, default)
    if value is None:
        if hinted and not optional:  # the config's own checks would fail with a TypeError
            raise ValueError(f"config field {name!r} does not take null")
        return None
    if optional and isinstance(value, str) and value.lower() in ("none", "null"):
        return None
    origin = typing.get_origin(kind)
    sequence = origin in (tuple, list, collections.abc.Sequence) or kind in (tuple, list)
    if origin is typing.Literal:
        choices = typing.get_args(kind)
        for choice in choices:  # 2009 from "2009": a Literal's values are not strings only
            if value == choice or (isinstance(value, str) and value == str(choice)):
                return choice
        listed = ", ".join(map(repr, choices))
        raise ValueError(f"config field {name!r} takes one of {listed}, got {value!r}")
    if not isinstance(value, str):
        if hinted:
            return _checked_json(value, kind, sequence, default, name)
        return tuple(value) if isinstance(value, list) and isinstance(default, tuple) else value
    if kind is bool:
        if value.lower() in ("1", "true", "yes", "on"):
            return True
        if value.lower() in ("0", "false", "no", "off"):
            return False
        raise ValueError(f"config field {name!r} expects true/false, got {value!r}")
    try:
        if kind is int:
            # An int default of an undeclared field may stand for a float one (T = 1).
            return int(value) if hinted or value.lstrip("+-").isdigit() else float(value)
        if kind is float:
            number = float(value)
            if math.isfinite(number):  # a results file cannot hold inf (strict JSON)
                return number
        if sequence:
            items = [v.strip() for v in value.split(",") if v.strip()]
            inner = typing.get_args(kind)
            item_kind = inner[0] if inner else (type(default[0]) if default else str)
            converted = [item_kind(v) if item_kind in (int, float, str) else v for v in items]
            as_tuple = isinstance(default, tuple) or origin is tuple or kind is tuple
            return tuple(converted) if as_tuple else converted
    except (TypeError, ValueError):
        raise ValueError(f"config field {name!r} cannot take the value {value!r}") from None
    if kind is float:
        raise ValueError(f"config field {name!r} takes a finite number, got {value!r}")
    return value


def _checked_json(value: Any, kind: Any, sequence: bool, default: Any, name: str) -> Any:
    """A JSON value for a field declared ``kind``, as that type, or a ValueError naming it."""
    number = isinstance(value, int | float) and not isinstance(value, bool)
    wrong = None
    if kind is bool and not isinstance(value, bool):
        wrong = "true or false"
    elif kind is int and not (number and float(value).is_integer()):
        wrong = "an integer"
    elif kind is float and not (number and math.isfinite(value)):
        wrong = "a finite number"
    elif sequence and not isinstance(value, list | tuple):
        wrong = "a list"
    if wrong is not None:
        raise ValueError(f"config field {name!r} expects {wrong}, got {value!r}")
    if kind is int:
        return int(value)
    if sequence:
        inner = [k for k in typing.get_args(kind) if k is not Ellipsis]
        if inner and inner[0] in (int, float, str, bool):  # each item checked as a field
            items = [_checked_json(item, inner[0], False, None, name) for item in value]
        else:
            items = list(value)
        if isinstance(default, tuple):
            return tuple(items)  # JSON has no tuples
    return value


def _apply_overrides(config: Any, overrides: dict[str, Any], who: str) -> Any:
    fields = {f.name: f for f in dataclasses.fields(config)}
    try:
        hints = typing.get_type_hints(type(config))
    except Exception:  # noqa: BLE001 - fall back on the defaults' types
        hints = {}
    changes = {}
    for key, value in overrides.items():
        if key not in fields:
            valid = ", ".join(fields) or "(none)"
            hint = did_you_mean(key, fields)
            raise ValueError(f"{who} has no config field {key!r}.{hint} Fields: {valid}")
        changes[key] = _coerce(value, hints.get(key), getattr(config, key), key)
    return dataclasses.replace(config, **changes)


def parse_overrides(items: list[str] | None) -> dict[str, str]:
    """``["a=1", "b=x"]`` -> ``{"a": "1", "b": "x"}`` (values are coerced later).

    Raises:
        ValueError: For an item without ``=``.
    """
    out: dict[str, str] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"config override {item!r} is not of the form key=value")
        out[key.strip()] = value.strip()
    return out


def _accepts(target: Any, name: str) -> bool:
    """Whether calling ``target`` takes a keyword argument ``name``."""
    try:
        parameters = inspect.signature(target).parameters.values()
    except (TypeError, ValueError):  # a builtin without a signature: pass nothing
        return False
    return any(
        (p.name == name and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))
        or p.kind is p.VAR_KEYWORD
        for p in parameters
    )


def construct(target: Any, config: Any = None, seed: int = 0, label: str | None = None) -> Any:
    """Call a recognizer class or factory with the ``config`` and ``seed`` it accepts.

    Every route that builds a recognizer (the CLI, :func:`make_recognizer`,
    :func:`gdgr_bench.harness.evaluate` and :func:`check_recognizer`) comes
    here, so a class that works in one works in all. ``seed`` (the sequence
    seed) is passed where the signature takes it, and left out where it does
    not (the README's minimal class has no ``__init__``).

    Raises:
        ValueError: If ``config`` is given and the target takes no ``config``:
            its fields cannot be overridden.
    """
    kwargs: dict[str, Any] = {}
    if config is not None:
        if not _accepts(target, "config"):
            who = label or getattr(target, "__qualname__", repr(target))
            raise ValueError(
                f"{who} takes no 'config' argument, so config overrides cannot reach it; "
                "give its __init__ a parameter config=None"
            )
        kwargs["config"] = config
    if _accepts(target, "seed"):
        kwargs["seed"] = seed
    return target(**kwargs)


def make_recognizer(
    name_or_path: str, config_overrides: dict[str, Any] | None = None, seed: int = 0
) -> Any:
    """Build a recognizer from a registry name or a ``"module:attr"`` path.

    The target is a class or factory, called through :func:`construct` (the
    registry's take ``config=None, seed=0``). Overrides replace fields of the
    default config (strings are coerced to the field's type, so CLI
    ``key=value`` pairs work).

    Args:
        name_or_path: ``"proximity"`` or ``"mypkg.mod:MyRecognizer"``.
        config_overrides: ``{field: value}`` applied to the default config.
        seed: Seed passed to the constructor.

    Raises:
        KeyError: For an unknown name (with did-you-mean and the valid names).
        ValueError: For a bad path or an unknown/ill-typed config field.
    """
    target = _resolve(name_or_path)
    if not callable(target):
        raise ValueError(f"{name_or_path!r} resolves to {target!r}, which is not callable")
    recognizer = construct(target, seed=seed, label=repr(name_or_path))
    if config_overrides:
        config = getattr(recognizer, "config", None)
        if not dataclasses.is_dataclass(config) or isinstance(config, type):
            raise ValueError(f"{name_or_path!r} has no dataclass config to override")
        config = _apply_overrides(config, dict(config_overrides), repr(name_or_path))
        recognizer = construct(target, config, seed, label=repr(name_or_path))
        if "seed" in config_overrides and _accepts(target, "seed"):
            # GRAQL, R&G and Meta-AURA take config.seed from the run's seed: the
            # override would run for no seed but its own, and be recorded for all.
            # Two probes: one could meet the override by chance, not both. (A
            # target that takes no seed keeps the override's: nothing to probe.)
            probes = [construct(target, config, seed + d, label=repr(name_or_path)) for d in (1, 2)]
            if [getattr(r.config, "seed", None) for r in probes] == [seed + 1, seed + 2]:
                raise ValueError(
                    f"config field 'seed': {name_or_path!r} takes its seed from the run's, "
                    "not from the config; choose the run's seeds instead (--seeds, "
                    "evaluate(seeds=...))"
                )
    return recognizer
