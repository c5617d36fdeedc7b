"""A scenario's typed options and named profiles: conversion, errors, the CLI and the document."""

from __future__ import annotations

import enum
import json
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from probrob.cli import main
from probrob.experiments import (NoOptions, ScenarioSpec, StepsProfile, compare, get_scenario, option,
                                 register_scenario, unregister_scenario)
from probrob.experiments.options import (check_world, convert_options, describe_fields, options_json,
                                         parse_option_texts, profile_name)

sys.path.insert(0, str(Path(__file__).parent))
import walk_fakes  # noqa: E402


class Light(enum.Enum):
    TRAINING = "training"
    CHANGED = "changed"


@dataclass(frozen=True)
class AllKinds:
    label: str = option("a", "a text")
    count: int = option(2, "a whole number")
    scale: float = option(1.0, "a real number")
    noisy: bool = option(False, "a switch")
    light: Light = option(Light.TRAINING, "a choice")
    names: tuple[str, ...] = option(("x",), "a list of texts")
    sizes: tuple[int, ...] = option((), "a list of whole numbers")


def test_text_values_convert_by_the_field_type():
    got = convert_options("s", AllKinds, {"label": "b", "count": "7", "scale": "2.5", "noisy": "yes",
                                          "light": "changed", "names": "p, q,,r", "sizes": "3,4"})
    assert got == AllKinds("b", 7, 2.5, True, Light.CHANGED, ("p", "q", "r"), (3, 4))
    assert convert_options("s", AllKinds, {"light": "CHANGED", "noisy": "0"}) == \
        AllKinds(light=Light.CHANGED, noisy=False)
    assert options_json(got) == {"label": "b", "count": 7, "scale": 2.5, "noisy": True,
                                 "light": "changed", "names": ["p", "q", "r"], "sizes": [3, 4]}


def test_typed_values_are_kept_and_checked():
    got = convert_options("s", AllKinds, {"count": np.int64(3), "scale": 2, "names": ["u"],
                                          "light": Light.CHANGED, "noisy": np.bool_(True)})
    assert got == AllKinds(count=3, scale=2.0, names=("u",), light=Light.CHANGED, noisy=True)
    assert type(got.count) is int and type(got.noisy) is bool
    assert type(got.scale) is float and convert_options("s", AllKinds, None) == AllKinds()
    assert convert_options("s", AllKinds, got) is got
    for key, value, expected in (("count", 2.5, "expected int"), ("count", True, "expected int"),
                                 ("noisy", "maybe", "expected bool"), ("scale", "fast", "expected float"),
                                 ("light", "dim", "expected one of training, changed"),
                                 ("names", 3, "expected tuple[str, ...]"), ("names", [1], "tuple[str"),
                                 ("label", 1, "expected str"), ("noisy", 1, "expected bool"),
                                 ("sizes", "1,b", "expected tuple[int, ...]")):
        with pytest.raises(ValueError) as err:
            convert_options("walk", AllKinds, {key: value})
        msg = str(err.value)
        assert f"option {key}:" in msg and expected in msg and "known options of scenario 'walk'" in msg
        assert "noisy (bool)" in msg and "count (int)" in msg


def test_unknown_options_name_the_known_ones():
    with pytest.raises(ValueError, match="has no option 'colour'; known options of scenario 's': label "):
        convert_options("s", AllKinds, {"colour": "red"})
    with pytest.raises(ValueError, match=r"has no option 'x'; .*: \(none\)"):
        convert_options("s", NoOptions, {"x": 1})
    with pytest.raises(ValueError, match="expected a mapping"):
        convert_options("s", AllKinds, ["label=a"])


def test_option_texts_and_profile_names():
    assert parse_option_texts(["a=1", "names=p,q", "e="]) == {"a": "1", "names": "p,q", "e": ""}
    for bad, word in ((["a"], "KEY=VALUE"), (["=1"], "KEY=VALUE"), (["a=1", "a=2"], "twice")):
        with pytest.raises(ValueError, match=word):
            parse_option_texts(bad)
    assert profile_name(None, False) == "full" and profile_name(None, True) == "fast"
    assert profile_name("fast", True) == "fast" and profile_name("medium", False) == "medium"
    with pytest.raises(ValueError, match="fast=True means profile='fast'"):
        profile_name("full", True)


def test_world_strings_that_carry_options_are_refused_with_the_replacement():
    @dataclass(frozen=True)
    class One:
        objects: tuple[str, ...] = option((), "objects")

    check_world("t", One, "tracking_table")
    check_world("t", One, "worlds/my_table.toml")
    cases = (("tracking_table:duck,mug", One, "use --world tracking_table --option objects=duck,mug"),
             ("coop_room,coop_far", One, "use --option objects=coop_room,coop_far"),
             ("a:b", AllKinds, "--option KEY=VALUE (label, count, scale, noisy, light, names, sizes)"),
             ("a,b", NoOptions, "scenario 't' has no options"))
    for world, options, hint in cases:
        with pytest.raises(ValueError, match="world: expected one world file or name") as err:
            check_world("t", options, world)
        assert hint in str(err.value)


def test_specs_check_their_options_type_and_profiles():
    base = walk_fakes.WALK

    @dataclass
    class Mutable:
        a: int = 1

    @dataclass(frozen=True)
    class NoDefault:
        a: int

    @dataclass(frozen=True)
    class Dicty:
        a: dict = None

    for options, word in ((Mutable, "frozen dataclass"), (NoDefault, "needs a default"),
                          (Dicty, "has type"), (AllKinds(), "frozen dataclass type")):
        with pytest.raises(ValueError, match=word):
            replace(base, options=options)
    for profiles, word in (({"full": StepsProfile()}, "missing 'fast'"),
                           ({"full": StepsProfile(), "fast": AllKinds()}, "expected an instance"),
                           ({"full": StepsProfile(), "fast": StepsProfile(), "a b": StepsProfile()},
                            "names like"),
                           ({"full": {"n_steps": 3}, "fast": {"n_steps": 1}}, "expected an instance")):
        with pytest.raises(ValueError, match=word):
            replace(base, profiles=profiles)
    with pytest.raises(ValueError, match="immutable"):
        option([1, 2], "a list")
    with pytest.raises(ValueError, match="no profile 'medium'; known: full, fast"):
        base.resolve_profile("medium")
    assert describe_fields(StepsProfile, base.profiles["fast"]) == [
        ("n_steps", "int | None", 12, "steps per episode (None: the world file's)")]


@dataclass(frozen=True)
class WalkOptions:
    """Options of the walk-options test scenario."""

    repeat: int = option(1, "copies of each scenario step count, n_steps * repeat")


@dataclass(frozen=True)
class WalkSizes:
    n_steps: int = option(25, "steps")


def make_repeated_walk(world, options, profile):
    return walk_fakes.RandomWalkScenario(n_steps=profile.n_steps * options.repeat)


@pytest.fixture
def walk_options():
    spec = ScenarioSpec(**{**walk_fakes.WALK.__dict__, "name": "walk-options",
                           "make_scenario": make_repeated_walk, "options": WalkOptions,
                           "profiles": {"full": WalkSizes(), "fast": WalkSizes(4),
                                        "tiny": WalkSizes(2)}})
    register_scenario(spec, replace=True)
    yield spec
    unregister_scenario(spec.name)


def test_make_scenario_gets_the_objects_and_the_document_records_them(walk_options):
    doc = compare("walk-options", ["kalman"], runs=1, options={"repeat": 3}, profile="tiny")
    assert doc["n_steps"] == 6 and doc["profile"] == "tiny" and doc["fast"] is False
    assert doc["options"] == {"repeat": 3}
    fast = compare("walk-options", ["kalman"], runs=1, fast=True)
    assert (fast["n_steps"], fast["profile"], fast["fast"], fast["options"]) == (4, "fast", True,
                                                                                 {"repeat": 1})
    assert compare("walk-options", ["kalman"], runs=1)["n_steps"] == 25


def test_cli_options_profiles_and_list(walk_options, tmp_path):
    runner = CliRunner()
    out = tmp_path / "doc.json"
    res = runner.invoke(main, ["compare", "walk-options", "-e", "kalman", "-n", "1", "-o", "repeat=2",
                               "--profile", "tiny", "--no-figures", "--out", str(tmp_path / "r"),
                               "--json", str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert (doc["n_steps"], doc["options"], doc["profile"]) == (4, {"repeat": 2}, "tiny")
    res = runner.invoke(main, ["compare", "walk-options", "-e", "kalman", "-n", "1", "--fast",
                               "--no-figures", "--out", str(tmp_path / "r"), "--json", str(out)])
    assert res.exit_code == 0 and json.loads(out.read_text())["profile"] == "fast"
    for args, words in ((["-o", "repeat=many"], ("option repeat: expected int", "repeat (int)")),
                        (["--fast", "--profile", "tiny"], ("fast=True means profile='fast'",)),
                        (["--world", "walk:long"], ("use --world walk --option repeat=long",))):
        bad = runner.invoke(main, ["compare", "walk-options", *args])
        assert bad.exit_code == 1 and len(bad.output.strip().splitlines()) == 1, bad.output
        assert all(w in bad.output for w in words), bad.output
    listed = runner.invoke(main, ["list"]).output
    block = listed[listed.index("walk-options:"):].split("\n")
    assert "  options (-o KEY=VALUE):" in block
    assert "    repeat = 1   int: copies of each scenario step count, n_steps * repeat" in block
    assert any(line.startswith("  profiles (--profile NAME; --fast = fast): full* (n_steps=25); "
                               "fast (n_steps=4); tiny (n_steps=2)") for line in block)


def test_every_built_in_scenario_lists_a_full_and_a_fast_profile():
    result = CliRunner().invoke(main, ["list"])
    assert result.exit_code == 0
    for name in ("corridor", "localization", "arm", "cooperative", "tracking", "recovery",
                 "recovery_nbv"):
        spec = get_scenario(name)
        assert {"full", "fast"} <= set(spec.profiles)
        assert spec.profiles["full"] != spec.profiles["fast"], name
    assert "    objects = (empty)   tuple[str, ...] (a comma-separated list): " in result.output
    assert "    workpiece = wedge   str: " in result.output
