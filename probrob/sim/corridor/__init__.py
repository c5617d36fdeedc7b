"""The corridor lecture in PyBullet: the scenario and the measurement of its door detector.

:class:`~probrob.sim.corridor.scenario.CorridorScenario` produces the episodes (a robot
driving along a corridor, a side camera looking for doors);
:func:`~probrob.sim.corridor.stats.measure_detector` measures the detector's statistics
that the world file's ``[corridor.detector_model]`` states (``python -m
probrob.sim.corridor.stats``; not imported here, so that ``-m`` runs it once).
"""

from probrob.sim.corridor.scenario import CorridorScenario

__all__ = ["CorridorScenario"]
