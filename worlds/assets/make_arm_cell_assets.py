"""Write the assets of the eye-in-hand arm cell (``worlds/arm_cell.toml``).

Run from anywhere: ``python worlds/assets/make_arm_cell_assets.py``. The files are committed;
this script is how they were made, and re-running it gives the same files (seeded).

* ``irb120.urdf`` -- the ABB IRB 120 from its DH table (:func:`probrob.geometry.urdf.dh_to_urdf`),
  its links ``base_link``, ``link_1`` .. ``link_6`` and ``flange`` (= the DH flange frame).
* ``arm_charuco.png`` + ``arm_charuco.obj`` / ``.mtl`` / ``.urdf`` -- the ChArUco board of
  :data:`BOARD` (:func:`probrob.arm.charuco.board_image`, 100 px per square) on a quad whose
  vertices are given in the **board frame** (x right, y down the image, z into the board,
  origin at the chessboard's outer top-left corner), so the body's frame *is* the board
  frame and the world file's pose of the body is ``T_world_board``. (pybullet's box
  primitive maps a quarter of a texture onto each face, too loose for a calibrated marker.)
* ``arm_*.png`` -- procedural textures of the plate, floor, walls, table and objects: random
  shapes and speckle so that ORB finds corners everywhere the camera looks.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from probrob.arm.charuco import CharucoSpec, board_image
from probrob.geometry.dh import IRB120
from probrob.geometry.urdf import IRB120_MAX_SPEED, dh_to_urdf

HERE = Path(__file__).resolve().parent
SEED = 20260502
#: The board on the base plate (the scenario reads the same numbers from arm_cell.toml).
BOARD = CharucoSpec(squares_x=7, squares_y=5, square_length=0.04, marker_length=0.03,
                    dictionary="DICT_5X5_100")
BOARD_PPS = 100                # pixels per square of the texture (finer than the VGA view: no aliasing)
BOARD_MARGIN = 0.5             # white margin, squares


def write_urdf() -> None:
    (HERE / "irb120.urdf").write_text(dh_to_urdf(IRB120, name="irb120", radius=0.045,
                                                 max_speed=IRB120_MAX_SPEED))


def _quad(name: str, x0: float, y0: float, x1: float, y1: float) -> None:
    """``arm_<name>.obj/.mtl/.urdf``: a quad over [x0, x1] x [y0, y1] (z = 0) of the body
    frame showing ``arm_<name>.png`` once (texture coordinates 0 and 1 at its corners), its
    top row at y = y0, the face looking along -z (wound counter-clockwise seen from -z)."""
    obj = [f"mtllib arm_{name}.mtl", f"o {name}",
           f"v {x0:.6f} {y0:.6f} 0", f"v {x1:.6f} {y0:.6f} 0",
           f"v {x1:.6f} {y1:.6f} 0", f"v {x0:.6f} {y1:.6f} 0",
           "vt 0 1", "vt 1 1", "vt 1 0", "vt 0 0", "vn 0 0 -1",
           f"usemtl {name}", "f 1/1/1 3/3/1 2/2/1", "f 1/1/1 4/4/1 3/3/1", ""]
    (HERE / f"arm_{name}.obj").write_text("\n".join(obj))
    (HERE / f"arm_{name}.mtl").write_text(f"newmtl {name}\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\n"
                                          f"map_Kd arm_{name}.png\n")
    (HERE / f"arm_{name}.urdf").write_text(
        f'<?xml version="1.0"?>\n<robot name="arm_{name}">\n  <link name="{name}">\n'
        '    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
        '</inertial>\n'
        f'    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="arm_{name}.obj"'
        ' scale="1 1 1"/></geometry></visual>\n  </link>\n</robot>\n')


def write_board() -> None:
    img = board_image(BOARD, BOARD_PPS, BOARD_MARGIN)
    cv2.imwrite(str(HERE / "arm_charuco.png"), img, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    m = round(BOARD_MARGIN * BOARD_PPS) / BOARD_PPS * BOARD.square_length   # margin (m)
    sx, sy = BOARD.size
    # the image's edges at the quad's corners; detected corners still scatter by ~0.4 % in
    # scale about the true projection (TinyRenderer's texture sampling), which tilts a
    # plain PnP of this small board: the SLAM anchor uses the depth too (slam/anchor.py)
    _quad("charuco", -m, -m, sx + m, sy + m)


def write_plate(rng: np.random.Generator, size: int = 768, extent_m: float = 1.0) -> None:
    """The base plate's top: painted steel with labels, bolts and marks, one texel ~1.3 mm,
    on a quad of ``extent_m`` square centred on its body frame (seen from -z: lay it with
    z down)."""
    yy, xx = np.mgrid[0:size, 0:size] / size
    smooth = cv2.GaussianBlur(rng.standard_normal((size // 16, size // 16)), (0, 0), 1.5)
    smooth = cv2.resize(smooth, (size, size), interpolation=cv2.INTER_CUBIC)
    base = 150 + 40 * smooth / (np.abs(smooth).max() + 1e-9) + 10 * np.sin(40 * xx + 13 * yy)
    base = 6 * np.round(base / 6)                       # banded: smaller PNG, more edges
    img = np.repeat(np.clip(base, 0, 255)[..., None], 3, axis=2).astype(np.uint8)
    img = np.ascontiguousarray(img)
    grey_levels = [20, 60, 100, 200, 235]
    for _ in range(260):
        g = int(grey_levels[rng.integers(len(grey_levels))])
        colour = tuple(int(np.clip(g + c, 0, 255)) for c in rng.integers(-30, 30, 3))
        x, y = (int(v) for v in rng.integers(0, size, 2))
        r = int(rng.integers(6, 40))
        kind = rng.integers(5)
        if kind == 0:
            cv2.circle(img, (x, y), r, colour, -1, cv2.LINE_AA)
        elif kind == 1:
            cv2.rectangle(img, (x, y), (x + r, y + int(rng.integers(6, 40))), colour, -1)
        elif kind == 2:
            pts = (rng.integers(-r, r, (int(rng.integers(3, 6)), 2)) + [x, y]).astype(np.int32)
            cv2.fillPoly(img, [pts], colour, cv2.LINE_AA)
        elif kind == 3:
            x2, y2 = x + int(rng.integers(-150, 150)), y + int(rng.integers(-150, 150))
            cv2.line(img, (x, y), (x2, y2), colour, int(rng.integers(2, 8)), cv2.LINE_AA)
        else:
            text = "".join(chr(c) for c in rng.integers(65, 91, int(rng.integers(2, 6))))
            cv2.putText(img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, r / 20.0, colour,
                        max(1, r // 10), cv2.LINE_AA)
    cv2.imwrite(str(HERE / "arm_plate.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR),
                [cv2.IMWRITE_PNG_COMPRESSION, 9])
    h = extent_m / 2
    _quad("plate", -h, -h, h, h)


def _shapes(rng: np.random.Generator, size: int, base, n: int, palette, max_r: int) -> np.ndarray:
    """Random filled circles, rectangles and lines on a speckled background (uint8 RGB)."""
    speckle = 18 * rng.standard_normal((size, size, 1))
    img = np.clip(np.array(base) * 255 + speckle, 0, 255).astype(np.uint8)
    for _ in range(n):
        colour = tuple(int(c) for c in (np.array(palette[rng.integers(len(palette))]) * 255))
        x, y = (int(v) for v in rng.integers(0, size, 2))
        r = int(rng.integers(3, max_r))
        kind = rng.integers(3)
        if kind == 0:
            cv2.circle(img, (x, y), r, colour, -1)
        elif kind == 1:
            cv2.rectangle(img, (x, y), (x + r, y + int(rng.integers(3, max_r))), colour, -1)
        else:
            x2, y2 = (int(v) for v in rng.integers(0, size, 2))
            cv2.line(img, (x, y), (x2, y2), colour, int(rng.integers(1, 4)))
    return img


def _tile(img: np.ndarray) -> np.ndarray:
    """A motif tiled 4 x 4: pybullet's box puts a quarter of the texture on each face."""
    return np.tile(img, (4, 4, 1))


def _save(name: str, rgb: np.ndarray) -> None:
    cv2.imwrite(str(HERE / f"arm_{name}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                [cv2.IMWRITE_PNG_COMPRESSION, 9])


def write_textures() -> None:
    rng = np.random.default_rng(SEED)
    dark = [(0.1, 0.1, 0.12), (0.2, 0.25, 0.5), (0.55, 0.1, 0.1), (0.1, 0.4, 0.15)]
    light = [(0.95, 0.9, 0.3), (0.9, 0.9, 0.9), (0.3, 0.7, 0.9), (0.95, 0.55, 0.2)]
    _save("floor", _tile(_shapes(rng, 64, (0.35, 0.33, 0.3), 40, light, 10)))
    _save("wall", _tile(_shapes(rng, 64, (0.8, 0.8, 0.76), 50, dark, 12)))
    _save("table", _tile(_shapes(rng, 64, (0.55, 0.4, 0.25), 40, dark + light, 10)))
    _save("crate", _tile(_shapes(rng, 32, (0.3, 0.45, 0.7), 25, light, 7)))


if __name__ == "__main__":
    write_urdf()
    write_board()
    write_plate(np.random.default_rng(SEED + 1))
    write_textures()
