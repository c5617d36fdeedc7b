"""The plug-in's corridor estimator: probrob's particle filter with Metropolis resampling."""

from __future__ import annotations

from typing import Any

from probrob.corridor import ParticleFilter

from probrob_plugin_demo.kernels import metropolis_resample

N_PARTICLES = 2000


def make_metropolis_pf(scenario: Any) -> ParticleFilter:
    """Factory ``(scenario) -> Estimator``: reads only the scenario's public models."""
    return ParticleFilter(scenario.corridor_map, scenario.odometry_noise, scenario.detector_model,
                          n_particles=N_PARTICLES, resampler=metropolis_resample)
