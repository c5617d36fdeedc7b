"""The eye-in-hand arm lecture in PyBullet: an arm following the paper's test motions with
an RGB-D camera on its flange (:class:`~probrob.sim.arm.scenario.ArmCellScenario`)."""

from probrob.sim.arm.scenario import TRAJECTORIES, ArmCellScenario

__all__ = ["ArmCellScenario", "TRAJECTORIES"]
