"""The cooperative RGB-D pose estimation lecture in PyBullet (Wang, Sekercioglu & Drummond
2015): snapshots of robot teams in several data sets
(:class:`~probrob.sim.cooperative.scenario.CooperativeScenario`)."""

from probrob.sim.cooperative.scenario import (DEFAULT_DATASETS, CooperativeConfig, CooperativeScenario,
                                              quantize_depth, read_cooperative_config, sensing_range)

__all__ = ["CooperativeConfig", "CooperativeScenario", "read_cooperative_config",
           "DEFAULT_DATASETS", "quantize_depth", "sensing_range"]
