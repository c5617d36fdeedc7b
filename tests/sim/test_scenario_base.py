"""ScenarioBase as a user writes a scenario with it: a typed, frozen config read from the
world file's table (errors name file, key and expected type before any world opens), and
the lifecycle (close twice, ``with``, repr, reset before step, the episode's end)."""

import dataclasses
from enum import Enum

import numpy as np
import pytest

from probrob.core import ClosedError, NotResetError, WorldError
from probrob.core.scenario import Scenario
from probrob.sim.scenario import ScenarioBase, check_count, config_fields, read_config, setting

from .test_world import BALL

# the ball-and-camera world of the World tests, with a scenario table
WORLD = BALL.replace('name = "minimal"', 'name = "ball_drop"\nscenario = "ball_drop"') + """
[ball_drop]
camera = "cam"
height_m = [0.5, 2.0]
mode = "uniform"
{extra}
[ball_drop.noise]
std_m = 0.01
"""


class Mode(Enum):
    UNIFORM = "uniform"
    FIXED = "fixed"


@dataclasses.dataclass(frozen=True, kw_only=True)
class NoiseConfig:
    std_m: float = setting("float", 0.0, minimum=0.0)


@dataclasses.dataclass(frozen=True, kw_only=True)
class BallDropConfig:
    camera: str = setting("str")
    height_m: tuple[float, float] = setting("vector", length=2, minimum=0.0)
    n_steps: int = setting("int", 3, minimum=0)
    mode: Mode = setting("str", "fixed", convert=Mode)
    noise: NoiseConfig = setting(NoiseConfig, None)
    label: str = "not a key of the table"


class BallDrop(ScenarioBase):
    """A user's scenario: the ball starts at a random height; each step it is lifted by a
    noisy 1 cm; the observation is the camera's mean grey level."""

    name = table = "ball_drop"
    config_class = BallDropConfig
    set_up = 0

    def __init__(self, world, *, n_steps=None):
        n_steps = check_count("n_steps", n_steps, 0, optional=True)
        spec = self._load(world)
        self.n_steps = self.config.n_steps if n_steps is None else n_steps
        self._open_world(spec, setup=self._setup)

    def _setup(self):
        type(self).set_up += 1
        if self.config.camera not in self.world.cameras:
            raise ValueError(f"camera: no camera {self.config.camera!r}")
        self.camera = self.world.cameras[self.config.camera]

    def _observe(self):
        return float(self.camera.render().rgb.mean()), {"truth": np.array([self._z]), "t": self._t}

    def reset(self, seed=None):
        start, self._noise_seed = self._begin_episode(seed, 2)
        self._noise = np.random.default_rng(self._noise_seed)
        self._z = float(np.random.default_rng(start).uniform(*self.config.height_m))
        return self._observe()

    def step(self):
        self._advance()
        self._z += 0.01 + self.config.noise.std_m * self._noise.standard_normal()
        obs, info = self._observe()
        return 0.01, obs, info


@pytest.fixture
def world(write_world):
    return write_world(WORLD.format(extra=""))


def test_the_table_becomes_a_typed_frozen_config(world):
    with BallDrop(world) as scenario:
        c = scenario.config
        assert isinstance(c, BallDropConfig) and c.height_m == (0.5, 2.0) and c.n_steps == 3
        assert c.mode is Mode.UNIFORM and c.noise == NoiseConfig(std_m=0.01)
        assert c.label == "not a key of the table"
        with pytest.raises(dataclasses.FrozenInstanceError):
            c.n_steps = 4
        assert scenario.world_path == str(world) and scenario.n_steps == 3
        assert isinstance(scenario, Scenario)
    assert set(config_fields(BallDropConfig)) == {"camera", "height_m", "n_steps", "mode", "noise"}


@pytest.mark.parametrize("extra, key, expected", [
    ("n_steps = 2.5\n", "ball_drop.n_steps", "expected an integer, got float 2.5"),
    ("speed = 1\n", "ball_drop.speed", "unknown key"),
    ("mode = 'sideways'\n", "ball_drop.mode", "'sideways' is not a valid Mode"),
    ("[ball_drop.noise]\nstd_m = -0.1\n", "ball_drop.noise.std_m", "expected a value >= 0.0"),
])
def test_bad_keys_name_the_file_the_key_and_what_was_expected(write_world, extra, key, expected):
    text = WORLD.format(extra="").replace("[ball_drop.noise]\nstd_m = 0.01\n", "")
    keep = "" if extra.startswith("mode") else 'mode = "uniform"\n'      # a key given once
    path = write_world(text.replace('mode = "uniform"\n', keep + extra))
    before = BallDrop.set_up
    with pytest.raises(WorldError) as err:
        BallDrop(path)
    message = str(err.value)
    assert message.startswith(str(path)) and f"key '{key}'" in message and expected in message
    assert BallDrop.set_up == before                 # refused before any world was opened


def test_missing_key_and_other_scenario(write_world):
    path = write_world(WORLD.format(extra="").replace('camera = "cam"\n', "", 1))
    with pytest.raises(WorldError, match=r"key 'ball_drop.camera': missing required key \(a string\)"):
        BallDrop(path)
    other = write_world(WORLD.format(extra="").replace('scenario = "ball_drop"', 'scenario = "corridor"')
                        .replace("[ball_drop", "[corridor"), name="other.toml")
    with pytest.raises(WorldError, match="world.scenario.*expected 'ball_drop' for BallDrop"):
        BallDrop(other)


def test_a_failing_set_up_closes_the_world_again(write_world, monkeypatch):
    opened = []
    real = BallDrop._open_world

    def spy(self, spec, **kw):
        try:
            return real(self, spec, **kw)
        finally:
            opened.append(self.world)

    monkeypatch.setattr(BallDrop, "_open_world", spy)
    path = write_world(WORLD.format(extra="").replace('camera = "cam"', 'camera = "nope"'))
    with pytest.raises(ValueError, match="camera"):
        BallDrop(path)
    assert opened and opened[0].closed


def test_lifecycle(world):
    scenario = BallDrop(world, n_steps=2)
    assert repr(scenario) == f"BallDrop({str(world)!r}, n_steps=2)"
    with pytest.raises(NotResetError, match=r"BallDrop.step: call reset\(seed\) first"):
        scenario.step()
    obs0, info0 = scenario.reset(seed=5)
    assert info0["t"] == 0 and [scenario.step()[2]["t"] for _ in range(2)] == [1, 2]
    with pytest.raises(ValueError, match="the episode has 2 steps"):
        scenario.step()
    again = scenario.reset(seed=np.random.SeedSequence(5))
    assert again[0] == obs0 and again[1]["truth"] == info0["truth"]
    scenario.close()
    scenario.close()                                 # safe twice
    with pytest.raises(ClosedError):
        scenario.reset(seed=5)
    with pytest.raises(ClosedError):
        with scenario:
            pass


def test_check_count_and_read_config_refuse_bad_values(tmp_path):
    assert check_count("n", 3, 1) == 3 and check_count("n", None, 1, optional=True) is None
    for bad in (0, 1.0, True, None):
        with pytest.raises(ValueError, match="n: expected an int >= 1"):
            check_count("n", bad, 1)
    with pytest.raises(WorldError, match=r"key 'x.noise.std_m': expected a value >= 0.0"):
        read_config(BallDropConfig, {"camera": "c", "height_m": [1, 2], "noise": {"std_m": -1.0}},
                    where="x", file=tmp_path / "w.toml")
    with pytest.raises(ValueError, match="kind"):
        setting(dict)


def test_every_packaged_scenario_uses_the_base():
    from probrob.sim.arm import ArmCellScenario
    from probrob.sim.cooperative import CooperativeScenario
    from probrob.sim.corridor import CorridorScenario
    from probrob.sim.localization import LocalizationScenario
    from probrob.sim.tracking import TrackingScenario

    for cls in (ArmCellScenario, CooperativeScenario, CorridorScenario, LocalizationScenario,
                TrackingScenario):
        assert issubclass(cls, ScenarioBase)
        assert cls.config_class.__dataclass_params__.frozen
        for name in ("__enter__", "__exit__", "__repr__", "_check_open"):
            assert name not in vars(cls), f"{cls.__name__} writes its own {name}"
