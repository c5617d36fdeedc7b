"""A scenario's configuration, declared: typed options and named size profiles.

A :class:`~probrob.experiments.ScenarioSpec` declares two kinds of settings, each a frozen
dataclass whose fields are made with :func:`option` (a default and one line of help):

* ``options`` -- a dataclass *type*: what a user may choose about the experiment (the
  objects to track, the workpiece, the data sets). ``probrob compare -o KEY=VALUE`` and
  ``compare(options={...})`` fill it; a field's type says how a text value converts
  (:data:`OPTION_TYPES`). A scenario without options keeps the empty :class:`NoOptions`.
* ``profiles`` -- named instances of one dataclass holding every size that differs
  between a quick look and a full run (steps, particles, episodes, snapshots), declared
  once: at least ``"full"`` (the default) and ``"fast"`` (``--fast``, CI, the notebooks'
  quick mode). A scenario with nothing to shrink keeps :class:`NoProfile` for both.

``make_scenario(world, options, profile)`` and a ``run`` hook receive the two objects
themselves, never strings to parse.

Example
-------
>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class WalkOptions:
...     targets: tuple[str, ...] = option(("a", "b"), "targets the robot visits, in order")
>>> convert_options("walk", WalkOptions, {"targets": "b,c"})
WalkOptions(targets=('b', 'c'))
"""

from __future__ import annotations

import dataclasses
import enum
import numbers
import os
import typing
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

#: The profile every comparison uses unless told otherwise, and the quick one.
DEFAULT_PROFILE = "full"
FAST_PROFILE = "fast"
_HELP = "probrob.help"
_TRUE, _FALSE = ("true", "yes", "on", "1"), ("false", "no", "off", "0")
#: The field types an option may have (and ``tuple[T, ...]`` of the scalar ones).
OPTION_TYPES = (str, int, float, bool, enum.Enum)


@dataclass(frozen=True)
class NoOptions:
    """A scenario without options."""


@dataclass(frozen=True)
class NoProfile:
    """A scenario whose quick and full runs are the same size."""


def option(default: Any, help: str) -> Any:
    """A field of an options or profile dataclass: its default and one line of help.

    The help is what ``probrob list`` prints beside the field.
    """
    if isinstance(default, (list, dict, set)):
        raise ValueError(f"default: expected an immutable value (a tuple for a list), got {default!r}")
    if not isinstance(help, str) or not help:
        raise ValueError(f"help: expected one line of text, got {help!r}")
    return dataclasses.field(default=default, metadata={_HELP: help})


@dataclass(frozen=True)
class StepsProfile:
    """The size of a run of a scenario whose quick and full runs differ in length only."""

    n_steps: int | None = option(None, "steps per episode (None: the world file's)")


def _frozen_dataclass(cls: Any) -> bool:
    return isinstance(cls, type) and dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen


def field_types(cls: type) -> dict[str, Any]:
    """``field name -> type`` of a dataclass, with its string annotations resolved."""
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)}


def _element(tp: Any) -> Any | None:
    """``T`` of ``tuple[T, ...]`` (None for any other type)."""
    args = typing.get_args(tp)
    if typing.get_origin(tp) is tuple and len(args) == 2 and args[1] is Ellipsis:
        return args[0]
    return None


def _scalar(tp: Any) -> bool:
    return tp in (str, int, float, bool) or (isinstance(tp, type) and issubclass(tp, enum.Enum))


def type_text(tp: Any) -> str:
    """How ``probrob list`` and the errors name a field's type."""
    inner = _element(tp)
    if inner is not None:
        return f"tuple[{type_text(inner)}, ...] (a comma-separated list)"
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return "one of " + ", ".join(str(m.value) for m in tp)
    return getattr(tp, "__name__", str(tp))


def check_options_type(cls: Any) -> type:
    """``cls`` if it is a frozen dataclass whose fields all have defaults and an option type.

    Raises
    ------
    ValueError
        Naming the offending field.
    """
    if not _frozen_dataclass(cls):
        raise ValueError(f"options: expected a frozen dataclass type, got {cls!r}")
    for f in dataclasses.fields(cls):
        tp = field_types(cls)[f.name]
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ValueError(f"options: field {f.name!r} of {cls.__name__} needs a default")
        if not (_scalar(tp) or (_element(tp) is not None and _scalar(_element(tp)))):
            raise ValueError(f"options: field {f.name!r} of {cls.__name__} has type {tp!r}; "
                             "expected str, int, float, bool, an Enum or tuple[T, ...] of those")
    return cls


def check_profiles(profiles: Any) -> dict[str, Any]:
    """``profiles`` as a dict of name -> instance of one frozen dataclass, with "full" and "fast".

    Raises
    ------
    ValueError
        A missing ``"full"`` or ``"fast"``, a name that is not a word, or profiles of
        different types.
    """
    if not isinstance(profiles, Mapping):
        raise ValueError(f"profiles: expected a mapping name -> profile, got {type(profiles).__name__}")
    out = dict(profiles)
    missing = [n for n in (DEFAULT_PROFILE, FAST_PROFILE) if n not in out]
    if missing:
        raise ValueError(f"profiles: expected at least {DEFAULT_PROFILE!r} and {FAST_PROFILE!r}, "
                         f"missing {', '.join(map(repr, missing))}")
    kind = type(out[DEFAULT_PROFILE])
    for name, value in out.items():
        if not (isinstance(name, str) and name.replace("-", "_").isidentifier()):
            raise ValueError(f"profiles: expected names like 'fast', got {name!r}")
        if not _frozen_dataclass(type(value)) or type(value) is not kind:
            raise ValueError(f"profiles: {name!r} is a {type(value).__name__}; expected an instance "
                             f"of the frozen dataclass {kind.__name__} like {DEFAULT_PROFILE!r}")
    return out


def describe_fields(cls: type, instance: Any = None) -> list[tuple[str, str, Any, str]]:
    """``(name, type text, value, help)`` per field; the value is the default, or ``instance``'s."""
    types = field_types(cls)
    return [(f.name, type_text(types[f.name]),
             getattr(instance, f.name) if instance is not None else f.default,
             f.metadata.get(_HELP, "")) for f in dataclasses.fields(cls)]


def _known(scenario: str, cls: type) -> str:
    fields = describe_fields(cls)
    listed = "; ".join(f"{name} ({tp})" for name, tp, _, _ in fields) or "(none)"
    return f"known options of scenario {scenario!r}: {listed}"


def _parse_scalar(tp: Any, text: str) -> Any:
    if tp is str:
        return text
    if tp is bool:
        low = text.strip().lower()
        if low in _TRUE or low in _FALSE:
            return low in _TRUE
        raise ValueError(text)
    if tp in (int, float):
        return tp(text.strip())
    for member in tp:                              # an Enum: by value or by name
        if text.strip() in (str(member.value), member.name) or text.strip().upper() == member.name:
            return member
    raise ValueError(text)


def _convert(tp: Any, value: Any) -> Any:
    """``value`` (typed, or text as on the command line) as type ``tp``; ValueError if not."""
    inner = _element(tp)
    if inner is not None:
        if isinstance(value, str):
            value = [v for v in (p.strip() for p in value.split(",")) if v]
        if not isinstance(value, (list, tuple)):
            raise ValueError(value)
        return tuple(_convert(inner, v) for v in value)
    if isinstance(value, str):
        return _parse_scalar(tp, value)
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return tp(value)
    if isinstance(value, bool) or isinstance(value, np.bool_):
        if tp is bool:
            return bool(value)
    elif tp is float and isinstance(value, numbers.Real):
        return float(value)
    elif tp is int and isinstance(value, numbers.Integral):
        return int(value)
    raise ValueError(value)


def convert_options(scenario: str, cls: type, values: Any = None) -> Any:
    """An instance of the options dataclass ``cls`` of ``scenario`` from ``values``.

    Parameters
    ----------
    scenario : str
        The scenario's name (for the messages).
    cls : type
        Its options dataclass.
    values : None, instance of ``cls`` or mapping of str to value
        ``None``: the defaults. A mapping's values are typed values or text
        (``"duck,mug"`` for a tuple, ``"true"`` for a bool, an Enum's value or name).

    Raises
    ------
    ValueError
        An unknown option, or a value that does not convert, naming the option, the
        expected type and the scenario's known options; a value the options class
        itself refuses (its ``__post_init__``, whose message starts with the option's
        name), with that message and the known options.
    """
    if values is None:
        return cls()
    if isinstance(values, cls):
        return values
    if not isinstance(values, Mapping):
        raise ValueError(f"options: expected a mapping option -> value or a {cls.__name__}, "
                         f"got {type(values).__name__}")
    types = field_types(cls)
    kwargs = {}
    for key, value in values.items():
        if key not in types:
            raise ValueError(f"options: scenario {scenario!r} has no option {key!r}; "
                             f"{_known(scenario, cls)}")
        try:
            kwargs[key] = _convert(types[key], value)
        except (ValueError, TypeError):
            raise ValueError(f"option {key}: expected {type_text(types[key])}, got {value!r}; "
                             f"{_known(scenario, cls)}") from None
    try:
        return cls(**kwargs)
    except ValueError as err:               # the options class's own check (its __post_init__)
        raise ValueError(f"option {err}; {_known(scenario, cls)}") from None


def parse_option_texts(texts: Any) -> dict[str, str]:
    """``["objects=duck,mug", "workpiece=box"]`` (the CLI's ``-o``) as a dict of texts.

    Raises
    ------
    ValueError
        An item without ``=`` or a key given twice.
    """
    out: dict[str, str] = {}
    for text in texts:
        key, sep, value = str(text).partition("=")
        if not sep or not key.strip():
            raise ValueError(f"option: expected KEY=VALUE, got {text!r}")
        if key.strip() in out:
            raise ValueError(f"option: {key.strip()!r} given twice")
        out[key.strip()] = value
    return out


def options_json(options: Any) -> dict[str, Any]:
    """The options as JSON values (tuples as lists, Enums as their values), for the document."""
    def plain(v: Any) -> Any:
        if isinstance(v, enum.Enum):
            return v.value
        if isinstance(v, tuple):
            return [plain(x) for x in v]
        return v

    return {f.name: plain(getattr(options, f.name)) for f in dataclasses.fields(options)}


def profile_name(profile: str | None, fast: bool) -> str:
    """The profile asked for: ``profile``, or ``"fast"`` when ``fast`` (its alias)."""
    if not isinstance(fast, bool):
        raise ValueError(f"fast: expected a bool, got {fast!r}")
    if profile is None:
        return FAST_PROFILE if fast else DEFAULT_PROFILE
    if fast and profile != FAST_PROFILE:
        raise ValueError(f"fast: fast=True means profile={FAST_PROFILE!r}, but profile={profile!r}")
    return profile


def check_world(scenario: str, options: type, world: Any) -> None:
    """Refuse a ``world`` that is not one world file or name (a list, a ``NAME:...`` suffix).

    Such strings once carried the options of ``scenario`` (its dataclass ``options``); the
    message says which option replaces them (``tracking_table:duck,mug`` -> ``--world
    tracking_table --option objects=duck,mug``).
    """
    if world is None:
        return
    if not isinstance(world, (str, os.PathLike)):
        raise ValueError(f"world: expected a world file or name, got {type(world).__name__}")
    text = os.fspath(world)
    if ":" not in text and "," not in text:
        return
    name, colon, rest = text.partition(":")
    fields = [f.name for f in dataclasses.fields(options)]
    if len(fields) == 1:
        hint = (f"use --world {name} --option {fields[0]}={rest}" if colon and name
                else f"use --option {fields[0]}={rest if colon else text}")
    elif fields:
        hint = f"give the world alone and the rest as --option KEY=VALUE ({', '.join(fields)})"
    else:
        hint = f"scenario {scenario!r} has no options"
    raise ValueError(f"world: expected one world file or name, got {text!r}; {hint} "
                     "(options={...} in Python)")
