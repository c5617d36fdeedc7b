"""Every bad input a user can give the ``probrob`` command is one error line naming it.

One catalogue, one test: world files with assets of the wrong kind (a URDF that is not one,
a texture that is not an image, a mesh that is not a mesh, a missing file), malformed TOML,
a wrongly typed value for every key of every table of the world schema and of the corridor
scenario's table (derived from the schemas, so a new key is covered without editing this
file), every scenario's options (derived from their typed dataclasses), the command's own
options and the exercise commands' destinations. Each case must exit non-zero without a
traceback, with a message naming the file, the key or the option. The catalogue runs
in-process through click's CliRunner; a few cases run again in a real process, where
pybullet's own printing and the interpreter's traceback would show.

Assets outside the world file's folder (``../shared/x.png``, an absolute path) are allowed:
:func:`test_assets_outside_the_world_folder_are_allowed`.
"""

from __future__ import annotations

import dataclasses
import enum
import os
import subprocess
import sys
import tomllib
import typing
from pathlib import Path
from typing import Any, Callable

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from probrob.cli import main
from probrob.experiments.options import field_types
from probrob.experiments.registry import list_scenarios
from probrob.sim.corridor.scenario import CorridorConfig
from probrob.sim.paths import worlds_dir
from probrob.sim.scenario import config_fields
from probrob.sim.tomltext import dumps
from probrob.sim.worldfile import TABLE_FIELDS

REPO = Path(__file__).resolve().parents[1]
ROBOT_URDF = (worlds_dir() / "assets" / "mobile_base.urdf").as_posix()
FAST = ["--fast", "--runs", "1", "--no-figures"]
EXERCISE = "bayes_update"

Case = Callable[[Path], tuple[list[str], list[str]]]
CASES: dict[str, Case] = {}


def case(name: str) -> Callable[[Case], Case]:
    def register(fn: Case) -> Case:
        assert name not in CASES, name
        CASES[name] = fn
        return fn
    return register


# -- world files ----------------------------------------------------------------------------
def corridor_tree() -> dict[str, Any]:
    """The packaged corridor world as a TOML tree, its robot's URDF an absolute path."""
    tree = tomllib.loads((worlds_dir() / "corridor.toml").read_text())
    tree["robot"]["urdf"] = ROBOT_URDF
    return tree


def write_tree(folder: Path, name: str, tree: dict[str, Any]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.toml"
    path.write_text(dumps(tree))
    return path


def compare_world(path: Path) -> list[str]:
    return ["compare", "corridor", "--world", str(path), *FAST, "--out", str(path.parent / "out")]


def urdf_text(link: str = "") -> str:
    return f'<?xml version="1.0"?>\n<robot name="r"><link name="base">{link}</link></robot>\n'


def mesh_urdf(mesh: str) -> str:
    return urdf_text(f'<visual><geometry><mesh filename="{mesh}"/></geometry></visual>')


def png_bytes() -> bytes:
    return cv2.imencode(".png", np.full((8, 8, 3), 120, np.uint8))[1].tobytes()


#: name -> (files beside the world, the extra body's keys, key named in the error, asset named)
ASSETS: dict[str, tuple[dict[str, str | bytes], dict[str, Any], str, str]] = {
    "urdf_not_xml": ({"thing.urdf": "not a urdf at all"}, {"urdf": "thing.urdf"}, "urdf", "thing.urdf"),
    "urdf_not_robot": ({"page.urdf": "<html><body/></html>"}, {"urdf": "page.urdf"}, "urdf", "page.urdf"),
    "urdf_no_links": ({"empty.urdf": '<robot name="r"/>'}, {"urdf": "empty.urdf"}, "urdf", "empty.urdf"),
    "urdf_missing": ({}, {"urdf": "gone.urdf"}, "urdf", "gone.urdf"),
    "urdf_is_image": ({"pic.urdf": png_bytes()}, {"urdf": "pic.urdf"}, "urdf", "pic.urdf"),
    "mesh_obj_garbage": ({"m.urdf": mesh_urdf("m.obj"), "m.obj": "v 1 2\nf a b\n"},
                         {"urdf": "m.urdf"}, "urdf", "m.obj"),
    "mesh_obj_binary": ({"m.urdf": mesh_urdf("m.obj"), "m.obj": bytes(range(256)) * 4},
                        {"urdf": "m.urdf"}, "urdf", "m.obj"),
    "mesh_stl_garbage": ({"m.urdf": mesh_urdf("m.stl"), "m.stl": b"\0" * 90},
                         {"urdf": "m.urdf"}, "urdf", "m.stl"),
    "mesh_dae_not_collada": ({"m.urdf": mesh_urdf("m.dae"), "m.dae": "<svg/>"},
                             {"urdf": "m.urdf"}, "urdf", "m.dae"),
    "mesh_unknown_format": ({"m.urdf": mesh_urdf("m.ply"), "m.ply": "ply\n"},
                            {"urdf": "m.urdf"}, "urdf", "m.ply"),
    "mesh_missing": ({"m.urdf": mesh_urdf("gone.obj")}, {"urdf": "m.urdf"}, "urdf", "gone.obj"),
    "urdf_texture_not_image": (
        {"t.urdf": urdf_text('<visual><geometry><box size="1 1 1"/></geometry><material name="m">'
                             '<texture filename="t.png"/></material></visual>'), "t.png": "text"},
        {"urdf": "t.urdf"}, "urdf", "t.png"),
    "texture_not_image": ({"poster.png": "this is not a PNG"}, {"texture": "poster.png"},
                          "texture", "poster.png"),
    "texture_truncated_png": ({"cut.png": png_bytes()[:40]}, {"texture": "cut.png"}, "texture", "cut.png"),
    "texture_missing": ({}, {"texture": "gone.png"}, "texture", "gone.png"),
    "texture_is_folder": ({"folder.png/x": ""}, {"texture": "folder.png"}, "texture", "folder.png"),
}


def _asset_case(name: str) -> Case:
    files, body, key, asset = ASSETS[name]

    def build(tmp: Path) -> tuple[list[str], list[str]]:
        folder = tmp / name
        for rel, content in files.items():
            path = folder / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            (path.write_bytes if isinstance(content, bytes) else path.write_text)(content)
        tree = corridor_tree()
        extra = {"name": "extra", "position": [0.0, 0.0, -5.0]}
        if "urdf" not in body:
            extra.update(shape="box", size=[0.1, 0.1, 0.1])
        tree["bodies"].append({**extra, **body})
        world = write_tree(folder, "world", tree)
        return compare_world(world), [str(world), f"bodies[{len(tree['bodies']) - 1}].{key}", asset]
    return build


for _name in ASSETS:
    case(_name)(_asset_case(_name))


@case("robot_urdf_not_a_urdf")
def _robot_urdf(tmp: Path) -> tuple[list[str], list[str]]:
    folder = tmp / "robot_urdf"
    folder.mkdir()
    (folder / "base.urdf").write_text("<robot")
    tree = corridor_tree()
    tree["robot"]["urdf"] = "base.urdf"
    world = write_tree(folder, "world", tree)
    return compare_world(world), [str(world), "robot.urdf", "base.urdf"]


#: name -> the world file's bytes (not valid TOML, or not a world)
MALFORMED = {
    "toml_unterminated_string": b'[world]\nname = "corridor\n',
    "toml_duplicate_key": b'[world]\nname = "a"\nname = "b"\n',
    "toml_bad_header": b'[world\nname = "a"\n',
    "toml_not_utf8": b'[world]\nname = "\xff\xfe"\n',
    "toml_binary": bytes(range(256)),
    "toml_empty": b"",
    "toml_world_not_a_table": b'world = 3\n',
    "toml_unknown_table": b'[world]\nname = "a"\n[wrold]\nname = "b"\n',
    "toml_bodies_not_tables": b'bodies = [1, 2]\n[world]\nname = "a"\n',
}


def _malformed_case(name: str) -> Case:
    def build(tmp: Path) -> tuple[list[str], list[str]]:
        path = tmp / f"{name}.toml"
        path.write_bytes(MALFORMED[name])
        return compare_world(path), [str(path)]
    return build


for _name in MALFORMED:
    case(_name)(_malformed_case(_name))


@case("world_file_missing")
def _world_missing(tmp: Path) -> tuple[list[str], list[str]]:
    return compare_world(tmp / "nowhere.toml"), ["nowhere.toml"]


@case("world_file_is_a_folder")
def _world_folder(tmp: Path) -> tuple[list[str], list[str]]:
    (tmp / "folder.toml").mkdir()
    return compare_world(tmp / "folder.toml"), ["folder.toml"]


def _bad_values(spec: Any) -> list[tuple[str, Any]]:
    """(label, value) of a wrong type for a schema field, then the out-of-range ones."""
    wrong = {"float": "text", "int": 1.5, "bool": "yes", "str": 3, "vector": "text",
             "str_list": [1], "table": 3}
    out = [("type", wrong[spec.kind])]
    if spec.minimum is not None and spec.kind in ("float", "int"):
        out.append(("below_minimum", spec.minimum - 1))
    if spec.kind == "float":
        out.append(("infinite", float("inf")))
    if spec.kind == "vector":
        lengths = (spec.length,) if isinstance(spec.length, int) else spec.length or (3,)
        out.append(("nan", [float("nan")] * lengths[0]))
        if spec.length is not None:
            out.append(("wrong_length", [0.5] * (max(lengths) + 1)))
        if spec.minimum is not None:
            out.append(("below_minimum", [spec.minimum - 1] * lengths[0]))
    if spec.choices is not None:
        out.append(("not_a_choice", "no_such_choice"))
    return out


def _corridor_tables() -> dict[str, Any]:
    """``table path -> fields`` of the [corridor] table and its sub-tables."""
    out, todo = {}, [("corridor", CorridorConfig)]
    while todo:
        where, cls = todo.pop()
        out[where] = config_fields(cls)
        hints = typing.get_type_hints(cls)
        todo += [(f"{where}.{name}", hints[name]) for name, spec in out[where].items()
                 if spec.kind == "table" and dataclasses.is_dataclass(hints[name])]
    return out


def _table_in(tree: dict[str, Any], where: str) -> tuple[dict[str, Any], str]:
    """The table ``where`` names in ``tree`` (the first of an array), and its name in messages."""
    table: Any = tree
    shown = []
    for part in where.split("."):
        table = table.setdefault(part, {})
        if isinstance(table, list):
            table, part = table[0], f"{part}[0]"
        shown.append(part)
    return table, ".".join(shown)


def _schema_case(where: str, key: str, label: str, value: Any) -> Case:
    def build(tmp: Path) -> tuple[list[str], list[str]]:
        tree = corridor_tree()
        if where.startswith("robots"):
            tree["robots"] = [tree.pop("robot")]
        table, shown = _table_in(tree, where)
        table[key] = value
        world = write_tree(tmp, f"{shown}.{key}.{label}", tree)
        return compare_world(world), [str(world), f"{shown}.{key}"]
    return build


SCHEMA_TABLES = {**TABLE_FIELDS, "robots": TABLE_FIELDS["robot"], **_corridor_tables()}
for _where, _fields in SCHEMA_TABLES.items():
    for _key, _spec in _fields.items():
        for _label, _value in _bad_values(_spec):
            case(f"key_{_where}.{_key}_{_label}")(_schema_case(_where, _key, _label, _value))


# -- options ----------------------------------------------------------------------------------
def _bad_option_text(tp: Any) -> str:
    """A text the option's type refuses (or, for text, that names nothing the scenario knows)."""
    if typing.get_origin(tp) is tuple:                 # tuple[T, ...]: a bad T
        tp = typing.get_args(tp)[0]
    if tp in (int, float):
        return "not_a_number"
    if tp is bool:
        return "maybe"
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return "no_such_member"
    return "no_such_thing"


def _option_case(scenario: str, args: list[str], needles: list[str]) -> Case:
    def build(tmp: Path) -> tuple[list[str], list[str]]:
        return ["compare", scenario, *FAST, *args, "--out", str(tmp / "out")], needles
    return build


for _spec in list_scenarios():
    _s = _spec.name
    case(f"{_s}_option_unknown")(_option_case(_s, ["-o", "no_such_option=1"], ["no_such_option"]))
    case(f"{_s}_profile_unknown")(_option_case(_s, ["--profile", "huge"], ["profile", "huge"]))
    for _field, _tp in field_types(_spec.options).items():
        case(f"{_s}_option_{_field}")(
            _option_case(_s, ["-o", f"{_field}={_bad_option_text(_tp)}"], [_field]))

COMMAND_OPTIONS = {
    "runs_zero": (["--runs", "0"], ["--runs"]),
    "runs_negative": (["--runs", "-3"], ["--runs"]),
    "runs_text": (["--runs", "many"], ["--runs"]),
    "seed_negative": (["--seed", "-1"], ["--seed"]),
    "seed_text": (["--seed", "x"], ["--seed"]),
    "jobs_zero": (["--jobs", "0"], ["jobs"]),
    "jobs_text": (["--jobs", "all"], ["--jobs"]),
    "fast_and_profile": (["--profile", "full", "--fast"], ["fast", "profile"]),
    "option_without_value": (["-o", "objects"], ["option", "objects"]),
    "option_twice": (["-o", "x=1", "-o", "x=2"], ["option", "'x'"]),
    "world_list": (["--world", "corridor,pca_room"], ["world"]),
    "world_unknown_name": (["--world", "no_such_world"], ["no_such_world"]),
    "estimator_unknown": (["-e", "no_such_estimator"], ["no_such_estimator"]),
    "estimator_missing_file": (["-e", "nowhere/est.py:make"], ["nowhere/est.py"]),
    "estimator_missing_module": (["-e", "no_such_module_xyz:make"], ["no_such_module_xyz"]),
    "dask_scheduler_not_an_address": (["--dask-scheduler", "notaurl"], ["notaurl"]),
}
for _name, (_args, _needles) in COMMAND_OPTIONS.items():
    case(f"compare_{_name}")(_option_case("corridor", _args, _needles))


@case("compare_scenario_unknown")
def _unknown_scenario(tmp: Path) -> tuple[list[str], list[str]]:
    return ["compare", "no_such_scenario"], ["no_such_scenario"]


@case("bench_capability_unknown")
def _unknown_bench(tmp: Path) -> tuple[list[str], list[str]]:
    return ["bench", "no_such_capability", "--quick"], ["no_such_capability"]


# -- exercises ----------------------------------------------------------------------------------
@case("exercise_start_unknown")
def _start_unknown(tmp: Path) -> tuple[list[str], list[str]]:
    return ["exercise", "start", "no_such_exercise", str(tmp)], ["no_such_exercise"]


@case("exercise_start_into_a_file")
def _start_file(tmp: Path) -> tuple[list[str], list[str]]:
    (tmp / "file").write_text("x")
    return ["exercise", "start", EXERCISE, str(tmp / "file")], [str(tmp / "file")]


@case("exercise_start_dangling_link")
def _start_dangling(tmp: Path) -> tuple[list[str], list[str]]:
    dest = tmp / "student"
    dest.mkdir()
    (dest / f"{EXERCISE}.py").symlink_to(tmp / "outside" / "evil.py")
    return ["exercise", "start", EXERCISE, str(dest)], [f"{EXERCISE}.py", "symbolic link"]


@case("exercise_start_link_to_a_file")
def _start_link(tmp: Path) -> tuple[list[str], list[str]]:
    dest = tmp / "student"
    dest.mkdir()
    (tmp / "notes.txt").write_text("mine")
    (dest / f"{EXERCISE}.py").symlink_to(tmp / "notes.txt")
    return ["exercise", "start", EXERCISE, str(dest)], [f"{EXERCISE}.py", "symbolic link"]


@case("exercise_start_dest_dangling_link")
def _start_dest_dangling(tmp: Path) -> tuple[list[str], list[str]]:
    (tmp / "student").symlink_to(tmp / "gone")
    return ["exercise", "start", EXERCISE, str(tmp / "student")], [str(tmp / "student"), "symbolic link"]


@case("exercise_check_unknown")
def _check_unknown(tmp: Path) -> tuple[list[str], list[str]]:
    return ["exercise", "check", "no_such_exercise", str(tmp)], ["no_such_exercise"]


@case("exercise_check_no_student_file")
def _check_empty(tmp: Path) -> tuple[list[str], list[str]]:
    return ["exercise", "check", EXERCISE, str(tmp)], [f"{EXERCISE}.py"]


for _value in ("0", "-1", "nan"):
    case(f"exercise_check_timeout_{_value}")(
        lambda tmp, v=_value: (["exercise", "check", "--timeout", v, EXERCISE, str(tmp)], ["--timeout"]))


# -- the test -------------------------------------------------------------------------------------
def _error_line(stderr: str) -> str:
    """The one error line: ``probrob: error: ...`` or click's ``Error: ...``."""
    lines = [ln for ln in stderr.splitlines() if ln.startswith(("probrob: error:", "Error:"))]
    assert len(lines) == 1, f"expected one error line, got:\n{stderr}"
    return lines[0]


def _check(code: int, stderr: str, needles: list[str]) -> None:
    assert code != 0, stderr
    assert "Traceback" not in stderr, stderr
    line = _error_line(stderr)
    for needle in needles:
        assert needle in line, f"{needle!r} not named in: {line}"


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_input_is_one_error_line(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                      # a run that wrongly starts writes here
    argv, needles = CASES[name](tmp_path)
    result = CliRunner().invoke(main, argv)
    assert isinstance(result.exception, SystemExit), \
        f"{type(result.exception).__name__}: {result.exception}\n{result.stderr}"
    _check(result.exit_code, result.stderr, needles)
    assert not (tmp_path / "results").exists() and not list(tmp_path.rglob("results.json"))


#: Cases run again in a real process: pybullet's loaders, TOML, click's own usage errors, a link.
SUBPROCESS_CASES = ("urdf_no_links", "texture_not_image", "texture_truncated_png", "mesh_obj_garbage",
                    "toml_not_utf8",
                    "compare_runs_zero", "exercise_start_dangling_link")


@pytest.mark.parametrize("name", SUBPROCESS_CASES)
def test_bad_input_in_a_real_process(name, tmp_path):
    argv, needles = CASES[name](tmp_path)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-m", "probrob.cli", *argv], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    _check(proc.returncode, proc.stderr, needles)
    if "probrob: error:" in proc.stderr:              # nothing else on stderr but pybullet's banner
        others = [ln for ln in proc.stderr.splitlines()
                  if ln.strip() and not ln.startswith(("probrob: error:", "pybullet build time"))]
        assert not others, proc.stderr


def test_the_catalogue_covers_every_key_and_option():
    """A key added to a world table or an option added to a scenario has cases here."""
    for where, fields in SCHEMA_TABLES.items():
        for key in fields:
            assert f"key_{where}.{key}_type" in CASES
    for spec in list_scenarios():
        for field in field_types(spec.options):
            assert f"{spec.name}_option_{field}" in CASES
    assert {"world", "bodies", "robot", "cameras", "cameras.noise", "lights", "corridor",
            "corridor.detector_model"} <= set(SCHEMA_TABLES)


def test_exercise_start_never_writes_through_a_link(tmp_path):
    dest, outside = tmp_path / "student", tmp_path / "outside"
    dest.mkdir()
    outside.mkdir()
    (outside / "kept.py").write_text("mine")
    for target in (outside / "evil.py", outside / "kept.py"):     # dangling, then to a file
        (dest / f"{EXERCISE}.py").symlink_to(target)
        result = CliRunner().invoke(main, ["exercise", "start", EXERCISE, str(dest)])
        assert result.exit_code == 1 and "symbolic link" in result.stderr
        assert list(outside.iterdir()) == [outside / "kept.py"]
        assert (outside / "kept.py").read_text() == "mine"
        (dest / f"{EXERCISE}.py").unlink()
    result = CliRunner().invoke(main, ["exercise", "start", EXERCISE, str(dest)])
    assert result.exit_code == 0, result.stderr
    written = dest / f"{EXERCISE}.py"
    assert written.is_file() and not written.is_symlink() and "NotImplementedError" in written.read_text()


def test_assets_outside_the_world_folder_are_allowed(tmp_path):
    """A world may name assets beside it, above it (``../``) or by absolute path; a missing
    one is named by its resolved path."""
    from probrob.core.errors import WorldError
    from probrob.sim import load_world, read_world_file

    shared, folder = tmp_path / "shared", tmp_path / "worlds"
    shared.mkdir()
    (shared / "poster.png").write_bytes(png_bytes())
    tree = corridor_tree()                        # the robot's URDF: an absolute path elsewhere
    tree["bodies"].append({"name": "poster", "shape": "box", "size": [0.1, 0.1, 0.1],
                           "position": [0.0, 0.0, -5.0], "texture": "../shared/poster.png"})
    world = write_tree(folder, "world", tree)
    spec = read_world_file(world)
    assert spec.bodies[-1].texture == shared / "poster.png"
    assert spec.robots[0].urdf == Path(ROBOT_URDF)
    with load_world(world) as w:
        assert "poster" in w.bodies
    tree["bodies"][-1]["texture"] = "../shared/gone.png"
    world = write_tree(folder, "world", tree)
    with pytest.raises(WorldError, match=str(shared / "gone.png")):
        read_world_file(world)
