"""probrob.sim: PyBullet worlds from TOML files, cameras, robots and scenarios.

This is the only layer that imports pybullet. The capability packages
(:mod:`probrob.corridor`, ...) never do, so their estimators run on real images too.

The modules at the top of this package are the world kernel: :mod:`~probrob.sim.world`,
:mod:`~probrob.sim.worldfile` and :mod:`~probrob.sim.schema` (the TOML world file),
:mod:`~probrob.sim.camera`, :mod:`~probrob.sim.robots`, :mod:`~probrob.sim.paths`,
:mod:`~probrob.sim.assets`, :mod:`~probrob.sim.transforms`, :mod:`~probrob.sim.cache` (the
disk cache) and :mod:`~probrob.sim.scenario` (:class:`~probrob.sim.scenario.ScenarioBase`).
Each capability has a subpackage with its scenario: :mod:`probrob.sim.corridor`,
:mod:`probrob.sim.localization`, :mod:`probrob.sim.tracking`, :mod:`probrob.sim.arm`,
:mod:`probrob.sim.recovery`, :mod:`probrob.sim.cooperative`; it imports only the kernel,
:mod:`probrob.core` and its own lecture package.

PyBullet is the optional extra ``probrob[sim]``: without it, importing this package raises
:class:`~probrob.core.errors.MissingExtraError`, one line that says what to install.
"""

from probrob.core.errors import MissingExtraError


def require_pybullet(what: str = "rendering a world"):
    """Import and return :mod:`pybullet`, or raise :class:`MissingExtraError` in one line."""
    try:
        import pybullet
    except ModuleNotFoundError as exc:
        if exc.name != "pybullet":
            raise
        raise MissingExtraError(
            f"{what} needs PyBullet, which is not installed: "
            "pip install 'probrob[sim]' (wheels for CPython 3.10 and 3.11; on 3.12 and 3.13 "
            "pip builds it from source with a C++ compiler)", extra="sim", name="pybullet") from None
    return pybullet


require_pybullet("probrob.sim (the simulated worlds and their scenarios)")

from probrob.sim.camera import (  # noqa: E402  (after the check above, on purpose)
    Camera, Frame, apply_noise, decode_segmentation, depth_from_zbuffer, projection_matrix_from_K,
    view_matrix_from_pose,
)
from probrob.sim.paths import resolve_world_path, worlds_dir
from probrob.sim.rgbd_sensor import Calibration, RGBDSensorModel, degrade_rgbd, draw_calibration
from probrob.sim.robots import BaseMount, LinkMount, Robot, WorldMount
from probrob.sim.world import World, load_world
from probrob.sim.worldfile import (
    BodySpec, CameraSpec, LightSpec, NoiseSpec, RobotSpec, WorldSpec, read_world_file,
)

__all__ = [
    "Camera", "Frame", "apply_noise", "decode_segmentation", "depth_from_zbuffer", "projection_matrix_from_K",
    "view_matrix_from_pose", "resolve_world_path", "worlds_dir",
    "BaseMount", "LinkMount", "Robot", "WorldMount", "World", "load_world",
    "BodySpec", "CameraSpec", "LightSpec", "NoiseSpec", "RobotSpec", "WorldSpec",
    "read_world_file", "RGBDSensorModel", "Calibration", "degrade_rgbd", "draw_calibration",
]
