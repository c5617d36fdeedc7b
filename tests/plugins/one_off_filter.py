"""A one-off corridor estimator in a plain file, for ``-e path/to/one_off_filter.py:factory``.

It imports a helper module beside it, which only works while probrob runs this file (its
folder is on ``sys.path`` then and only then).
"""

from one_off_helper import CELL_M

from probrob.corridor import GridBayesFilter


def make_coarse_grid(scenario):
    """A grid filter with cells of ``CELL_M`` (the built-in one has 5 cm cells)."""
    return GridBayesFilter(scenario.corridor_map, scenario.odometry_noise, scenario.detector_model,
                           resolution=CELL_M)


NOT_A_FACTORY = 3
