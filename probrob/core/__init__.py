"""probrob.core: the estimator and policy interfaces, beliefs, resampling, statistics and metrics.

numpy and scipy only: importing this package never imports pybullet or matplotlib.
"""

from probrob.core import se3
from probrob.core.beliefs import Belief, GaussianBelief, GridBelief, ParticleBelief
from probrob.core.errors import (ClosedError, LikelihoodUnderflowError, NotResetError, PluginError,
                                 ProbrobError, WorldError)
from probrob.core.estimator import Estimate, Estimator
from probrob.core.policy import Policy
from probrob.core.metrics import (BiasStd, angle_error, bias_std_split, combine_rms, position_error,
                                  rate, rms, rotation_angle_error, summary, wrap_angle)
from probrob.core.resampling import (Resampler, get_resampler, multinomial_resample, residual_resample,
                                     stratified_resample, systematic_resample)
from probrob.core.scenario import Scenario
from probrob.core.seeding import as_generator, child_seeds
from probrob.core.stats import (ChiSquareInterval, HZResult, average_nees, chi2_bounds, henze_zirkler,
                                nees, nis)
from probrob.core.weights import check_weights, effective_sample_size, normalize_log_weights

__all__ = [
    "se3",
    "Belief", "GaussianBelief", "GridBelief", "ParticleBelief",
    "ClosedError", "LikelihoodUnderflowError", "NotResetError", "PluginError", "ProbrobError",
    "WorldError",
    "Estimate", "Estimator", "Policy", "Scenario", "as_generator", "child_seeds",
    "BiasStd", "angle_error", "bias_std_split", "combine_rms", "position_error", "rate", "rms",
    "rotation_angle_error", "summary", "wrap_angle",
    "Resampler", "get_resampler", "multinomial_resample", "residual_resample",
    "stratified_resample", "systematic_resample",
    "ChiSquareInterval", "HZResult", "average_nees", "chi2_bounds", "henze_zirkler", "nees", "nis",
    "check_weights", "effective_sample_size", "normalize_log_weights",
]
