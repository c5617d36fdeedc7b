"""probrob.experiments: estimators side by side on the same episodes, and the results document.

>>> from probrob.experiments import compare, metrics_table          # doctest: +SKIP
>>> doc = compare("corridor", runs=5, seed=0, jobs=2)               # doctest: +SKIP
>>> quick = compare("tracking", options={"objects": ("duck", "mug")},
...                 profile="fast")                                  # doctest: +SKIP
>>> print(metrics_table(doc))                                       # doctest: +SKIP

Importing this package imports neither pybullet nor matplotlib: the built-in scenarios are
registered on first use of the registry and build their simulations inside the workers.
"""

from probrob.experiments.episode import EpisodeResult
from probrob.experiments.options import NoOptions, NoProfile, StepsProfile, option
from probrob.experiments.registry import (
    ScenarioSpec,
    get_scenario,
    list_scenarios,
    register_scenario,
    unregister_scenario,
)
from probrob.experiments.results import diff_results, metrics_equal, read_json, strip_timing, write_json
from probrob.experiments.runner import compare, estimator_seed, record_episode, scenario_seed, versions
from probrob.experiments.snapshots import snapshot, snapshot_steps
from probrob.experiments.tables import metrics_table, results_table, summary_line

__all__ = [
    "EpisodeResult", "NoOptions", "NoProfile", "StepsProfile", "option", "ScenarioSpec", "get_scenario", "list_scenarios", "register_scenario",
    "unregister_scenario", "compare", "estimator_seed", "record_episode", "scenario_seed",
    "versions", "diff_results", "metrics_equal", "read_json", "strip_timing", "write_json",
    "snapshot", "snapshot_steps", "metrics_table", "results_table", "summary_line",
]
