"""Write the ``*_realistic.toml`` variants of the cooperative data sets and the arm cell.

The cooperative data sets also get a ``*_sensor_only.toml`` variant: the same sensor without
its per-run errors (no calibration, registration or temperature error), which separates
what the sensor's noise costs from what the calibration costs.

Run from anywhere: ``python worlds/assets/make_realistic_worlds.py``. Each variant is its
clean world file, unchanged but for a ``[cameras.sensor]`` table on every camera (the
Kinect v2 model of ``probrob.sim.rgbd_sensor``) and, in the cooperative data sets, the
scenario's own Kinect v1 depth noise switched off (the sensor model replaces it); the arm
cell also gets a board-pose calibration error. Edit the clean worlds or the tables below,
then re-run; ``tests/sim/test_realistic_worlds.py`` fails while a variant is out of date.

The per-run calibration errors (standard deviations) are our choices, stated here and in
the docs: the paper of each lecture says only that its cameras were calibrated before the
experiments (Wang et al. 2015, sec. 3.2; the eye-in-hand paper, sec. III-B), and names
calibration as the source of its remaining bias (sec. V-C).
"""

from __future__ import annotations

import re
from pathlib import Path

WORLDS = Path(__file__).resolve().parents[1]
COOPERATIVE = ("coop_room", "coop_lab", "coop_corridor", "coop_clutter", "coop_far")
ARM = ("arm_cell",)

#: The Kinect v2 of both lectures (the fields of probrob.sim.rgbd_sensor.RGBDSensorModel that
#: differ from its defaults, or that the docs should show).
SENSOR = {
    "model": '"kinect_v2"',
    "axial_coeffs_mm": "[1.5, -0.5, 0.3, 0.1]   # sigma_z(z, theta), Fankhauser et al. 2015",
    "lateral_std_px": "0.5",
    "flying_pixel_prob": "0.5",
    "quantization_m": "0.001                   # integer millimetres",
    "depth_bias_std_m": "0.002                 # per run: temperature drift",
    "misregistration_std_m": "0.002           # per run: colour-depth registration error",
    "misregistration_std_deg": "0.2",
    "intrinsics_rel_std": "0.005              # per run: fx, fy told 0.5 % off",
    "principal_point_std_px": "1.5",
}
#: The per-run errors of SENSOR, switched off in the ``_sensor_only`` variants.
PER_RUN = ("depth_bias_std_m", "misregistration_std_m", "misregistration_std_deg",
           "intrinsics_rel_std", "principal_point_std_px")
SENSOR_ONLY = {k: ("0.0" if k in PER_RUN else v) for k, v in SENSOR.items()}
ARM_SENSOR = {**SENSOR, "hand_eye_std_m": "0.002", "hand_eye_std_deg": "0.3"}
ARM_TABLE = {"board_pose_std_m": "0.003              # per run: the measured marker pose",
             "board_pose_std_deg": "0.3"}
#: (clean world, variant) of every file written.
VARIANTS = tuple((n, v) for n in COOPERATIVE for v in ("realistic", "sensor_only")) + \
    tuple((n, "realistic") for n in ARM)
COOPERATIVE_TABLE = {"depth_noise_scale": "0.0", "hole_fraction": "0.0", "depth_quantization": "0.0"}


def _table(name: str, values: dict[str, str]) -> str:
    return f"[{name}]\n" + "".join(f"{k} = {v}\n" for k, v in values.items())


def _with_sensor(text: str, sensor: dict[str, str]) -> str:
    """A ``[cameras.sensor]`` table at the end of every ``[[cameras]]`` entry."""
    lines = text.splitlines(keepends=True)
    out: list[str] = []
    in_camera = False
    for line in lines:
        header = line.strip().startswith("[")
        if header and in_camera and not line.strip().startswith("[cameras."):
            while out and not out[-1].strip():
                out.pop()
            out.append(_table("cameras.sensor", sensor) + "\n")
            in_camera = False
        if line.strip() == "[[cameras]]":
            in_camera = True
        out.append(line)
    return "".join(out)


def _set_keys(text: str, table: str, values: dict[str, str]) -> str:
    """Set (or append) ``values`` in the top-level ``[table]`` of ``text``."""
    start = text.index(f"[{table}]\n")
    end = text.find("\n[", start + 1)
    end = len(text) if end < 0 else end + 1
    body = text[start:end]
    for key, value in values.items():
        pattern = re.compile(rf"^{key}\s*=.*$", re.MULTILINE)
        if pattern.search(body):
            body = pattern.sub(f"{key} = {value}", body)
        else:
            body = body.rstrip("\n") + f"\n{key} = {value}\n"
    return text[:start] + body + text[end:]


def realistic(name: str, variant: str = "realistic") -> str:
    """The text of ``worlds/<name>_<variant>.toml`` (``"realistic"`` or ``"sensor_only"``)."""
    text = (WORLDS / f"{name}.toml").read_text()
    errors = ("with per-run calibration errors" if variant == "realistic" else
              "without per-run errors")
    header = (f"# The {variant} variant of worlds/{name}.toml, written by "
              f"worlds/assets/make_realistic_worlds.py\n# (do not edit: edit the clean world "
              f"and re-run): every camera is the Kinect v2 model of\n# probrob.sim.rgbd_sensor, "
              f"{errors}.\n#\n")
    text = re.sub(r'^name = "([^"]+)"', rf'name = "\1_{variant}"', text, count=1, flags=re.MULTILINE)
    text = re.sub(r'^description = "', 'description = "Realistic Kinect v2: ', text, count=1,
                  flags=re.MULTILINE)
    # the Gaussian depth noise of [cameras.noise] is the sensor model's axial noise now
    text = re.sub(r"^depth_std_m = .*$", "depth_std_m = 0.0", text, flags=re.MULTILINE)
    if name in ARM:
        return header + _set_keys(_with_sensor(text, ARM_SENSOR), "arm_cell", ARM_TABLE)
    sensor = SENSOR if variant == "realistic" else SENSOR_ONLY
    return header + _set_keys(_with_sensor(text, sensor), "cooperative", COOPERATIVE_TABLE)


def main() -> None:
    for name, variant in VARIANTS:
        path = WORLDS / f"{name}_{variant}.toml"
        path.write_text(realistic(name, variant))
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
