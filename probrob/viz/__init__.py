"""probrob.viz: figures drawn from a results document (matplotlib imported lazily).

Importing this package does not import matplotlib; each function does, when called.
"""

from probrob.viz.animation import belief_animation
from probrob.viz.figures import belief_snapshots, draw_snapshot, error_over_time, shade_doors
from probrob.viz.report import write_report

__all__ = ["belief_animation", "belief_snapshots", "draw_snapshot", "error_over_time", "shade_doors",
           "write_report"]
