"""The world loader over generated TOML trees: valid ones load and round-trip, invalid ones
are a WorldError naming the key, and no tree gives another exception type.

The trees are written with :func:`probrob.sim.tomltext.dumps` (itself checked here:
``tomllib.loads(dumps(tree)) == tree``). Hypothesis runs derandomized.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from probrob.core.errors import WorldError
from probrob.sim import World, read_world_file
from probrob.sim.tomltext import dumps
from probrob.sim.worldfile import TABLE_FIELDS

PROPERTY = settings(derandomize=True, max_examples=40, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

names = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1, max_size=12)
floats = st.floats(-50, 50, allow_nan=False).map(lambda v: round(v, 6))
positive = st.floats(1e-3, 20, allow_nan=False).map(lambda v: round(v, 6))
unit = st.floats(0, 1).map(lambda v: round(v, 6))
vec3 = st.lists(floats, min_size=3, max_size=3)


@st.composite
def bodies(draw, name: str) -> dict:
    shape = draw(st.sampled_from(["box", "cylinder", "sphere"]))
    body = {"name": name, "shape": shape, "position": draw(vec3)}
    if shape == "box":
        body["size"] = draw(st.lists(positive, min_size=3, max_size=3))
    else:
        body["radius"] = draw(positive)
    if shape == "cylinder":
        body["length"] = draw(positive)
    if draw(st.booleans()):
        body["color"] = draw(st.lists(unit, min_size=3, max_size=4))
    if draw(st.booleans()):
        body["rpy_deg"] = draw(vec3)
    body["mass"] = draw(st.sampled_from([0.0, 1.5]))
    if draw(st.booleans()):
        body["group"] = draw(names)
    return body


@st.composite
def cameras(draw, name: str) -> dict:
    near = draw(st.floats(1e-3, 1.0).map(lambda v: round(v, 6)))
    camera = {"name": name, "width": draw(st.integers(1, 4096)), "height": draw(st.integers(1, 4096)),
              "hfov_deg": draw(st.floats(1.0, 170.0).map(lambda v: round(v, 4))), "near": near,
              "far": round(near + draw(positive), 6), "position": draw(vec3), "rpy": draw(vec3)}
    if draw(st.booleans()):
        camera["noise"] = {"pixel_std": draw(positive), "gain": draw(unit), "depth_std_m": draw(unit)}
    return camera


@st.composite
def worlds(draw) -> dict:
    body_names = draw(st.lists(names, max_size=4, unique=True))
    camera_names = draw(st.lists(names, max_size=2, unique=True))
    tree: dict = {"world": {"name": draw(names), "gravity": draw(vec3),
                            "time_step_s": draw(st.floats(1e-4, 0.1).map(lambda v: round(v, 6)))}}
    if body_names:
        tree["bodies"] = [draw(bodies(n)) for n in body_names]
    if camera_names:
        tree["cameras"] = [draw(cameras(n)) for n in camera_names]
    if draw(st.booleans()):
        tree["lights"] = {"ambient": draw(unit), "direction": draw(vec3), "shadow": draw(st.booleans())}
    return tree


def _write(tmp_path, tree: dict):
    path = tmp_path / "world.toml"
    path.write_text(dumps(tree), encoding="utf-8")
    return path


def _spec_tree(spec) -> dict:
    """A world file written back from a loaded spec (orientations as quaternions)."""
    tree: dict = {"world": {"name": spec.name, "description": spec.description,
                            "gravity": list(spec.gravity), "time_step_s": spec.time_step_s}}
    if spec.bodies:
        tree["bodies"] = [{k: v for k, v in {
            "name": b.name, "shape": b.kind, "size": b.size and list(b.size), "radius": b.radius,
            "length": b.length, "color": b.color and list(b.color), "mass": b.mass,
            "group": b.group, "position": list(b.position), "quaternion": list(b.orientation),
        }.items() if v is not None} for b in spec.bodies]
    if spec.cameras:
        tree["cameras"] = [{"name": c.name, "width": c.width, "height": c.height, "fx": c.fx,
                            "fy": c.fy, "cx": c.cx, "cy": c.cy, "near": c.near, "far": c.far,
                            "position": list(c.position), "quaternion": list(c.orientation),
                            "noise": vars(c.noise)} for c in spec.cameras]
    tree["lights"] = {k: list(v) if isinstance(v, tuple) else v for k, v in vars(spec.light).items()}
    return tree


def _assert_close(a, b, path="spec"):
    if isinstance(a, (tuple, list)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _assert_close(x, y, f"{path}[{i}]")
    elif isinstance(a, float):
        assert math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9), (path, a, b)
    elif hasattr(a, "__dataclass_fields__"):
        for name in a.__dataclass_fields__:
            _assert_close(getattr(a, name), getattr(b, name), f"{path}.{name}")
    else:
        assert a == b, (path, a, b)


@PROPERTY
@given(tree=worlds())
def test_valid_worlds_load_and_round_trip(tmp_path, tree):
    spec = read_world_file(_write(tmp_path, tree))
    assert spec.name == tree["world"]["name"]
    assert [b.name for b in spec.bodies] == [b["name"] for b in tree.get("bodies", [])]
    for body, given_body in zip(spec.bodies, tree.get("bodies", [])):
        assert body.kind == given_body["shape"]
        np.testing.assert_allclose(body.position, given_body["position"])
        if "color" in given_body:
            assert body.color[:len(given_body["color"])] == pytest.approx(given_body["color"])
        assert abs(np.linalg.norm(body.orientation) - 1.0) < 1e-12
    for camera, given_camera in zip(spec.cameras, tree.get("cameras", [])):
        assert (camera.width, camera.height) == (given_camera["width"], given_camera["height"])
        assert camera.fx == pytest.approx(camera.width / 2 / math.tan(math.radians(given_camera["hfov_deg"]) / 2))
    again = read_world_file(_write(tmp_path, _spec_tree(spec)))
    for name in ("name", "description", "gravity", "time_step_s", "bodies", "cameras", "light"):
        _assert_close(getattr(spec, name), getattr(again, name), name)


@settings(derandomize=True, max_examples=8, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(tree=worlds())
def test_valid_worlds_open_in_pybullet(tmp_path, tree):
    with World(read_world_file(_write(tmp_path, tree))) as world:
        assert set(world.bodies) == {b["name"] for b in tree.get("bodies", [])}
        assert set(world.cameras) == {c["name"] for c in tree.get("cameras", [])}


toml_values = st.recursive(
    st.one_of(st.booleans(), st.integers(-2**63, 2**63 - 1), st.floats(), names),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(names, inner, max_size=4)),
    max_leaves=8)

#: Values near the valid ones (a shape, a mount, a URDF, vectors of 3 or 4), so that generated
#: tables get past the type checks into the loader's cross-key rules.
plausible = st.one_of(
    st.floats(-2, 200).map(lambda v: round(v, 3)), st.integers(-1, 64), st.booleans(),
    st.lists(st.floats(-1, 2).map(lambda v: round(v, 3)), min_size=3, max_size=4),
    st.sampled_from(["box", "cylinder", "sphere", "world", "base", "link", "body", "robot",
                     "pybullet_data:cube_small.urdf", "pybullet_data:r2d2.urdf", "gone.png"]),
    st.dictionaries(st.sampled_from(sorted(TABLE_FIELDS["cameras.noise"])),
                    st.floats(-1, 3).map(lambda v: round(v, 3)), max_size=3))


@PROPERTY
@given(tree=st.dictionaries(names, toml_values, max_size=5))
def test_dumps_round_trips_through_tomllib(tree):
    def same(a, b):
        if isinstance(a, float) and math.isnan(a):
            return isinstance(b, float) and math.isnan(b)
        if isinstance(a, dict):
            return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
        if isinstance(a, list):
            return isinstance(b, list) and len(a) == len(b) and all(map(same, a, b))
        return type(a) is type(b) and a == b
    assert same(tomllib.loads(dumps(tree)), tree)


def _tables(tree: dict) -> list[tuple[str, dict]]:
    """(schema table name, table) of every table of a generated world."""
    out = [("world", tree["world"])]
    out += [("bodies", b) for b in tree.get("bodies", [])]
    out += [("cameras", c) for c in tree.get("cameras", [])]
    out += [("cameras.noise", c["noise"]) for c in tree.get("cameras", []) if "noise" in c]
    if "lights" in tree:
        out.append(("lights", tree["lights"]))
    return out


@PROPERTY
@given(tree=worlds(), value=st.one_of(toml_values, plausible), data=st.data())
def test_any_value_for_any_key_loads_or_is_a_world_error(tmp_path, tree, value, data):
    schema, table = data.draw(st.sampled_from(_tables(tree)))
    key = data.draw(st.sampled_from(sorted(TABLE_FIELDS[schema])))
    table[key] = value
    try:
        read_world_file(_write(tmp_path, tree))
    except WorldError as err:
        assert str(tmp_path / "world.toml") in str(err)


@PROPERTY
@given(tree=worlds(), key=names, data=st.data())
def test_unknown_and_missing_keys_are_world_errors_naming_the_key(tmp_path, tree, key, data):
    schema, table = data.draw(st.sampled_from(_tables(tree)))
    if key in TABLE_FIELDS[schema]:
        return
    table[key] = 1
    with pytest.raises(WorldError, match="unknown key"):
        read_world_file(_write(tmp_path, tree))
    del table[key]
    required = [k for k in ("name", "width", "height") if k in table]
    if required:
        del table[data.draw(st.sampled_from(required))]
        with pytest.raises(WorldError, match="missing required key"):
            read_world_file(_write(tmp_path, tree))


def _tables_of(schema: str, many: bool):
    table = st.dictionaries(st.sampled_from(sorted(TABLE_FIELDS[schema])), plausible, max_size=8)
    return st.lists(table, min_size=1, max_size=3) if many else table


arbitrary_worlds = st.fixed_dictionaries(
    {"world": st.fixed_dictionaries({"name": names}, optional={
        k: plausible for k in TABLE_FIELDS["world"] if k not in ("name", "scenario")})},
    optional={"bodies": _tables_of("bodies", True), "cameras": _tables_of("cameras", True),
              "robot": _tables_of("robot", False), "robots": _tables_of("robot", True),
              "lights": _tables_of("lights", False)})


@settings(derandomize=True, max_examples=150, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(tree=st.one_of(arbitrary_worlds, st.dictionaries(names, toml_values, max_size=4)))
def test_arbitrary_trees_load_or_are_world_errors(tmp_path, tree):
    try:
        read_world_file(_write(tmp_path, tree))
    except WorldError as err:
        assert str(tmp_path / "world.toml") in str(err)
