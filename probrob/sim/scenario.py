"""What every PyBullet scenario repeats: the world file, its typed table and the lifecycle.

A scenario of :mod:`probrob.sim` subclasses :class:`ScenarioBase` (which follows the
:class:`probrob.core.scenario.Scenario` protocol, Gymnasium's ``Env`` conventions) and
declares its world-file table as a frozen dataclass whose fields are :func:`setting`\\ s::

    @dataclass(frozen=True, kw_only=True)
    class CorridorConfig:
        step_m: float = setting("float", 0.25, minimum=0.0)
        n_steps: int = setting("int", 60, minimum=0)

    class CorridorScenario(ScenarioBase):
        name = table = "corridor"
        config_class = CorridorConfig

:meth:`ScenarioBase.read_config` checks the world's ``[world] scenario`` and converts the
``[corridor]`` table with :func:`probrob.sim.schema.check_table` (an unknown key, a wrong
type or a missing key is a :class:`~probrob.core.WorldError` naming the file, the key and
what was expected) before any world is opened. The base then owns what each scenario used
to write for itself: ``world_path``, ``n_steps``, opening the world and closing it again if
the set-up fails, ``close()`` (safe twice), ``with``, ``repr``, and the episode
bookkeeping of ``reset(seed)`` and ``step()`` (:meth:`_begin_episode`, :meth:`_advance`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import numbers
import os
from collections.abc import Callable, Iterator
from typing import Any, ClassVar

import numpy as np

from probrob.core.errors import ClosedError, NotResetError, WorldError
from probrob.core.seeding import child_seeds
from probrob.sim.paths import resolve_world_path
from probrob.sim.schema import REQUIRED, Field, check_table, world_error
from probrob.sim.world import World
from probrob.sim.worldfile import WorldSpec, read_world_file

__all__ = ["ScenarioBase", "setting", "read_config", "config_fields", "check_count", "table_errors"]

_SCHEMA = "probrob.schema"


def setting(kind: str | type, default: Any = REQUIRED, *, length: int | tuple[int, ...] | None = None,
            choices: tuple[str, ...] | None = None, minimum: float | None = None,
            convert: Callable[[Any], Any] | None = None) -> Any:
    """A field of a config dataclass read from one key of a world-file table.

    Parameters
    ----------
    kind : str or dataclass type
        A :class:`probrob.sim.schema.Field` kind (``"float"``, ``"int"``, ``"str"``,
        ``"vector"``, ...), or a config dataclass for a sub-table, read with
        :func:`read_config` (``default=None``: an absent sub-table is read as an empty one).
    default : object
        The value when the key is absent (also the dataclass default); omitted: required.
    length, choices, minimum
        As for :class:`~probrob.sim.schema.Field`.
    convert : callable, optional
        Applied to the checked value (an Enum's constructor, say); a ``ValueError`` it
        raises becomes a ``WorldError`` naming the key.
    """
    if isinstance(kind, type):
        if not dataclasses.is_dataclass(kind) or default not in (REQUIRED, None):
            raise ValueError(f"kind: expected a Field kind, or a config dataclass with default None "
                             f"or none, got {kind!r} with {default!r}")
        return dataclasses.field(metadata={_SCHEMA: (Field("table", default), kind, convert)})
    schema = Field(kind, default, length=length, choices=choices, minimum=minimum)
    metadata = {_SCHEMA: (schema, None, convert)}
    if default is REQUIRED:
        return dataclasses.field(metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def config_fields(config_class: type) -> dict[str, Field]:
    """The table's keys of ``config_class`` and what each must hold (its :func:`setting`\\ s)."""
    return {f.name: f.metadata[_SCHEMA][0] for f in dataclasses.fields(config_class)
            if _SCHEMA in f.metadata}


def read_config(config_class: type, table: Any, *, where: str, file: str | os.PathLike,
                **extra: Any) -> Any:
    """Check ``table`` against the settings of ``config_class`` and build the config.

    ``where`` is the table's dotted name in messages (``"corridor"``); ``extra`` gives the
    fields that are not keys of the table (a data set's name, say).

    Raises
    ------
    probrob.core.WorldError
        Naming ``file``, the key and what was expected, before the config is built.
    """
    values = check_table(table, config_fields(config_class), where=where, file=file)
    for f in dataclasses.fields(config_class):
        if _SCHEMA not in f.metadata:
            continue
        _, nested, convert = f.metadata[_SCHEMA]
        key = f"{where}.{f.name}"
        if nested is not None:
            values[f.name] = read_config(nested, values[f.name] or {}, where=key, file=file)
        if convert is not None:
            try:
                values[f.name] = convert(values[f.name])
            except ValueError as err:
                raise world_error(file, key, str(err)) from None
    return config_class(**values, **extra)


@contextlib.contextmanager
def table_errors(file: str | os.PathLike, table: str) -> Iterator[None]:
    """Turn a ``ValueError`` of a model built from the table into a ``WorldError`` naming
    ``file`` and ``[table]`` (a checked value the model still refuses, say)."""
    try:
        yield
    except WorldError:
        raise
    except ValueError as err:
        raise WorldError(f"{os.fspath(file)}: [{table}]: {err}") from None


def check_count(name: str, value: Any, minimum: int, *, optional: bool = False) -> int | None:
    """``value`` as an int >= ``minimum`` (or ``None`` if ``optional``); ValueError naming ``name``."""
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{name}: expected an int >= {minimum}{' or None' if optional else ''}, "
                         f"got {value!r}")
    return int(value)


class ScenarioBase:
    """The lifecycle of a PyBullet scenario (see the module docstring).

    Class attributes a subclass sets
    --------------------------------
    name : str
        The scenario's name (``probrob compare NAME``).
    table : str
        The world file's table, and the value its ``[world] scenario`` must have.
    config_class : type
        The frozen dataclass of that table (fields made with :func:`setting`).

    Attributes
    ----------
    config : config_class
        The checked table (set by :meth:`_load`).
    world_path : str
        Absolute path of the world file.
    world : World or None
        The open world (None for a scenario that opens its worlds only while rendering).
    n_steps : int
        Steps of an episode after ``reset``.
    """

    name: ClassVar[str]
    table: ClassVar[str]
    config_class: ClassVar[type]

    world: World | None = None
    _owns_world = True
    _closed = False
    _t: int | None = None

    # -- the world file -------------------------------------------------------------------
    @classmethod
    def read_config(cls, spec: WorldSpec, **extra: Any) -> Any:
        """The scenario's table of ``spec`` as a ``config_class`` (``extra``: its fields that
        are not keys of the table).

        A subclass checks the keys against the world (bodies, cameras) by extending this.

        Raises
        ------
        probrob.core.WorldError
            The world is for another scenario, or the table is wrong (file, key, expected).
        """
        if spec.scenario != cls.table:
            raise world_error(spec.path, "world.scenario", f"expected {cls.table!r} for {cls.__name__}, "
                                                           f"got {spec.scenario!r}")
        return read_config(cls.config_class, spec.scenario_table, where=cls.table, file=spec.path,
                           **extra)

    def _load(self, world: str | os.PathLike) -> WorldSpec:
        """Read the world file named ``world``: sets ``world_path`` and ``config``."""
        spec = read_world_file(resolve_world_path(world))
        self.world_path = str(spec.path)
        self.config = self.read_config(spec)
        return spec

    def _open_world(self, spec: WorldSpec, *, gui: bool = False,
                    setup: Callable[[], None] | None = None) -> World:
        """Open ``spec``'s world and run ``setup``; a failing set-up closes the world again."""
        self.world = World(spec, gui=gui)
        self._owns_world = True
        if setup is not None:
            try:
                setup()
            except BaseException:
                self.world.close()
                raise
        return self.world

    # -- the episode ----------------------------------------------------------------------
    def _check_open(self) -> None:
        if self.world is not None:
            self.world._check_open()
        elif self._closed:
            raise ClosedError(f"{type(self).__name__} was closed")

    def _check_reset(self, what: str) -> None:
        if self._t is None:
            raise NotResetError(f"{type(self).__name__}.{what}: call reset(seed) first")

    def _begin_episode(self, seed: int | np.random.SeedSequence | None, n_streams: int
                       ) -> list[np.random.SeedSequence]:
        """Start of ``reset(seed)``: check the scenario is open, set step 0 and return
        ``n_streams`` independent child seeds of ``seed`` (:func:`~probrob.core.seeding.child_seeds`)."""
        self._check_open()
        seeds = child_seeds(seed, n_streams)
        self._t = 0
        return seeds

    def _advance(self, *, bounded: bool = True) -> int:
        """Start of ``step()``: check the scenario is open and reset (and, if ``bounded``, that
        the episode has a step left), then count the step; returns its index (1, 2, ...)."""
        self._check_open()
        self._check_reset("step")
        if bounded and self._t >= self.n_steps:
            raise ValueError(f"step: the episode has {self.n_steps} steps; call reset(seed)")
        self._t += 1
        return self._t

    # -- lifetime -------------------------------------------------------------------------
    def close(self) -> None:
        """Close the world if the scenario opened it (safe twice)."""
        if self.world is not None and self._owns_world:
            self.world.close()
        self._closed = True

    def __enter__(self) -> "ScenarioBase":
        self._check_open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _repr_world(self) -> Any:
        return self.world_path

    def _repr_fields(self) -> dict[str, Any]:
        return {"n_steps": self.n_steps}

    def __repr__(self) -> str:
        args = [repr(self._repr_world())] + [f"{k}={v!r}" for k, v in self._repr_fields().items()]
        return f"{type(self).__name__}({', '.join(args)})"
