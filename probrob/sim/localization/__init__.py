"""The grid POMDP localization lecture in PyBullet (Gechter, Thomas & Charpillet).

* :mod:`~probrob.sim.localization.scenario`: :class:`LocalizationScenario`, a robot with a
  forward and a side camera patrolling a grid of states;
* :mod:`~probrob.sim.localization.config`: the world file's ``[localization]`` table;
* :mod:`~probrob.sim.localization.database`: the database and test-base images, the space
  and transition models fit on them (cached on disk);
* :mod:`~probrob.sim.localization.motion`: executing the moves in the world.
"""

from probrob.localization.states import nearest_states
from probrob.sim.localization.config import (ActuatorNoise, LocalizationConfig, PoseModel, TestBase,
                                             read_localization_config)
from probrob.sim.localization.database import (build_space_model, build_transition_model, place_robot,
                                               recognition_rate, render_database, render_test_base,
                                               space_model_fingerprint, test_base_distances,
                                               test_base_offsets)
from probrob.sim.localization.motion import PyBulletExecutor, sample_transitions
from probrob.sim.localization.scenario import LocalizationScenario

__all__ = [
    "ActuatorNoise", "LocalizationConfig", "LocalizationScenario", "PoseModel", "PyBulletExecutor",
    "TestBase", "build_space_model", "build_transition_model",
    "nearest_states", "place_robot", "read_localization_config", "recognition_rate",
    "render_database", "render_test_base", "sample_transitions", "space_model_fingerprint",
    "test_base_distances", "test_base_offsets",
]
