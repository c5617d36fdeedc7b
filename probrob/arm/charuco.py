"""ChArUco board: generation, synthetic pinhole views, detection and board pose (OpenCV aruco).

The paper anchors the first camera pose in the robot base frame with a ChArUco board on the
base plate at a known pose (sec. II-B); this module gives T_camera_board from one grey image.

Board frame (OpenCV >= 4.6, checked in the tests): origin at the outer top-left corner of
the chessboard as drawn by :func:`board_image`, x along the rows to the right, y down the
image, z = x cross y into the board (away from a viewer of its printed face). Board point
(X, Y, 0) sits at pixel ``(margin_px - 0.5 + X * ppm, margin_px - 0.5 + Y * ppm)`` of the
generated image (pixel centres at integers, OpenCV's convention), ppm = pixels per metre.

References
----------
S. Garrido-Jurado, R. Munoz-Salinas, F. J. Madrid-Cuevas, M. J. Marin-Jimenez, "Automatic
generation and detection of highly reliable fiducial markers under occlusion", Pattern
Recognition 47(6), 2014 (the paper's ref. [17]); OpenCV ``cv::aruco::CharucoBoard``,
``CharucoDetector::detectBoard``, ``Board::matchImagePoints``, ``cv::solvePnP`` (IPPE).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.se3 import check_rigid
from probrob.geometry.camera import check_camera_matrix

__all__ = ["CharucoSpec", "BoardPose", "board_image", "render_board_view",
           "estimate_board_pose"]


@dataclass(frozen=True)
class CharucoSpec:
    """A ChArUco board's layout (the OpenCV board is built by :meth:`board`).

    Parameters
    ----------
    squares_x, squares_y : int
        Chessboard squares along x (columns) and y (rows), each >= 2.
    square_length : float
        Side of a chessboard square (m).
    marker_length : float
        Side of an ArUco marker (m), ``0 < marker_length < square_length``.
    dictionary : str
        Name of an OpenCV predefined dictionary (``"DICT_5X5_100"``), large enough for the
        board's ``squares_x * squares_y // 2`` markers.
    """

    squares_x: int = 7
    squares_y: int = 5
    square_length: float = 0.04
    marker_length: float = 0.03
    dictionary: str = "DICT_5X5_100"

    def __post_init__(self):
        for name in ("squares_x", "squares_y"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < 2:
                raise ValueError(f"{name}: expected an integer >= 2, got {v!r}")
        if not (np.isfinite(self.square_length) and self.square_length > 0):
            raise ValueError(f"square_length: expected a positive length, got {self.square_length!r}")
        if not (np.isfinite(self.marker_length) and 0 < self.marker_length < self.square_length):
            raise ValueError(f"marker_length: expected 0 < marker_length < square_length "
                             f"({self.square_length}), got {self.marker_length!r}")
        if not (self.dictionary.startswith("DICT_") and hasattr(cv2.aruco, self.dictionary)):
            raise ValueError(f"dictionary: expected an OpenCV predefined dictionary name such "
                             f"as 'DICT_5X5_100', got {self.dictionary!r}")
        n_markers = self.squares_x * self.squares_y // 2
        size = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary)) \
            .bytesList.shape[0]
        if n_markers > size:
            raise ValueError(f"dictionary: {self.dictionary} has {size} markers, the board "
                             f"needs {n_markers}")

    @property
    def size(self) -> tuple[float, float]:
        """Width and height of the chessboard (m)."""
        return self.squares_x * self.square_length, self.squares_y * self.square_length

    def board(self) -> cv2.aruco.CharucoBoard:
        """A new ``cv2.aruco.CharucoBoard`` of this layout."""
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard((self.squares_x, self.squares_y), self.square_length,
                                      self.marker_length, dictionary)

    def corner_points(self) -> NDArray[np.float64]:
        """Inner chessboard corners in the board frame, shape (n_corners, 3), ids in order."""
        return np.asarray(self.board().getChessboardCorners(), dtype=np.float64)


@dataclass(frozen=True)
class BoardPose:
    """A board pose estimated from one image.

    Attributes
    ----------
    T_camera_board : ndarray of shape (4, 4)
        Maps board coordinates into camera coordinates (OpenCV camera: x right, y down,
        z forward).
    n_corners : int
        ChArUco corners used.
    reprojection_rms_px : float
        RMS distance between the detected and the reprojected corners (pixels).
    corner_ids : ndarray of shape (n_corners,)
    """

    T_camera_board: NDArray[np.float64]
    n_corners: int
    reprojection_rms_px: float
    corner_ids: NDArray[np.int64]


def board_image(spec: CharucoSpec, pixels_per_square: int = 100,
                margin_squares: float = 0.5) -> NDArray[np.uint8]:
    """The board as a grey uint8 image (white margin), at an exact scale.

    Parameters
    ----------
    spec : CharucoSpec
    pixels_per_square : int
        Pixels per chessboard square; ppm = pixels_per_square / square_length.
    margin_squares : float
        White margin on every side, in squares (rounded to whole pixels).

    Returns
    -------
    ndarray of shape (squares_y * pps + 2 m, squares_x * pps + 2 m), uint8
        m = ``round(margin_squares * pixels_per_square)``. Board point (X, Y) is at pixel
        ``(m - 0.5 + X ppm, m - 0.5 + Y ppm)``.
    """
    if int(pixels_per_square) != pixels_per_square or pixels_per_square < 10:
        raise ValueError(f"pixels_per_square: expected an integer >= 10, got {pixels_per_square!r}")
    if not (np.isfinite(margin_squares) and margin_squares >= 0):
        raise ValueError(f"margin_squares: expected a number >= 0, got {margin_squares!r}")
    pps = int(pixels_per_square)
    m = int(round(margin_squares * pps))
    size = (spec.squares_x * pps + 2 * m, spec.squares_y * pps + 2 * m)
    return spec.board().generateImage(size, marginSize=m, borderBits=1)


def render_board_view(spec: CharucoSpec, T_camera_board: ArrayLike, K: ArrayLike,
                      image_size: tuple[int, int], *, background: int = 110,
                      margin_squares: float = 0.5) -> NDArray[np.uint8]:
    """A synthetic pinhole view of the planar board (no distortion), by one homography.

    A board point (X, Y, 0) is imaged at  s [u, v, 1]' = K [r1 r2 t] [X, Y, 1]',  so the board
    image is warped with  H = K [r1 r2 t] S,  S mapping its pixels to board metres. The
    board image is drawn at about twice the view's resolution and blurred before the warp
    (to avoid aliasing).

    Parameters
    ----------
    spec : CharucoSpec
    T_camera_board : array_like of shape (4, 4)
        Board pose in the camera frame; the board must lie in front of the camera.
    K : array_like of shape (3, 3)
    image_size : (width, height)
    background : int
        Grey level outside the board.
    margin_squares : float
        White margin of the board, in squares.

    Returns
    -------
    ndarray of shape (height, width), uint8
    """
    T = check_rigid(T_camera_board, "T_camera_board")
    K = check_camera_matrix(K)
    w, h = (int(v) for v in image_size)
    if w < 8 or h < 8:
        raise ValueError(f"image_size: expected (width, height) of at least 8 px, got {image_size}")
    # scale: pixels per metre of the view at the nearest board corner
    sx, sy = spec.size
    corners = np.array([[0, 0], [sx, 0], [0, sy], [sx, sy]], float)
    z = (T[:3, :2] @ corners.T + T[:3, 3:4])[2]
    if np.any(z <= 1e-3):
        raise ValueError("T_camera_board: expected the board in front of the camera (z > 0)")
    view_ppm = K[0, 0] / z.min()
    pps = int(np.clip(np.ceil(2 * view_ppm * spec.square_length), 20, 400))
    img = board_image(spec, pps, margin_squares)
    m = int(round(margin_squares * pps))
    ppm = pps / spec.square_length
    sigma = 0.5 * ppm / view_ppm                        # about half a view pixel
    if sigma > 0.3:
        img = cv2.GaussianBlur(img, (0, 0), sigma)
    S = np.array([[1 / ppm, 0, (0.5 - m) / ppm],       # board pixel -> (X, Y, 1)
                  [0, 1 / ppm, (0.5 - m) / ppm],
                  [0, 0, 1]])
    H = K @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]]) @ S
    return cv2.warpPerspective(img, H, (w, h), flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=int(background))


def estimate_board_pose(image: ArrayLike, spec: CharucoSpec | cv2.aruco.CharucoBoard, K: ArrayLike,
                        dist: ArrayLike | None = None, *, min_corners: int = 6,
                        detector: cv2.aruco.CharucoDetector | None = None) -> BoardPose | None:
    """T_camera_board from one image, or None when the board is not (usably) in view.

    ``CharucoDetector.detectBoard`` finds the markers and interpolates the chessboard
    corners, ``CharucoBoard.matchImagePoints`` pairs them with board points, and
    ``cv2.solvePnP`` (IPPE for a plane, then ``solvePnPRefineLM``) gives the pose.

    Parameters
    ----------
    image : array_like of shape (h, w) or (h, w, 3), uint8
        Grey or BGR image.
    spec : CharucoSpec or cv2.aruco.CharucoBoard
        The board to look for.
    K : array_like of shape (3, 3)
        Camera matrix.
    dist : array_like, optional
        OpenCV distortion coefficients (none by default).
    min_corners : int
        Fewer detected corners (or all on one line) give None.
    detector : cv2.aruco.CharucoDetector, optional
        Reused across calls to save building one (it must be for ``spec.board()``).

    Returns
    -------
    BoardPose or None
        None when no board, too few corners, collinear corners or a failed PnP.
    """
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 3:
        img = cv2.cvtColor(np.ascontiguousarray(img, dtype=np.uint8), cv2.COLOR_BGR2GRAY)
    if img.ndim != 2 or img.dtype != np.uint8 or min(img.shape) < 8:
        raise ValueError(f"image: expected a grey (h, w) or BGR (h, w, 3) uint8 image, got "
                         f"shape {img.shape} and dtype {img.dtype}")
    K = check_camera_matrix(K)
    dist = np.zeros(5) if dist is None else np.asarray(dist, dtype=np.float64).reshape(-1)
    if dist.size not in (4, 5, 8, 12, 14) or not np.all(np.isfinite(dist)):
        raise ValueError(f"dist: expected 4, 5, 8, 12 or 14 finite OpenCV distortion "
                         f"coefficients, got {dist.size}")
    if int(min_corners) != min_corners or min_corners < 4:
        raise ValueError(f"min_corners: expected an integer >= 4, got {min_corners!r}")
    if detector is None:
        if isinstance(spec, CharucoSpec):
            detector = cv2.aruco.CharucoDetector(spec.board())
        elif isinstance(spec, cv2.aruco.CharucoBoard):
            detector = cv2.aruco.CharucoDetector(spec)
        else:
            raise ValueError(f"spec: expected a CharucoSpec or a cv2.aruco.CharucoBoard, got "
                             f"{type(spec).__name__}")
    board = detector.getBoard()
    corners, ids, _, _ = detector.detectBoard(img)
    if ids is None or len(ids) < min_corners:
        return None
    if board.checkCharucoCornersCollinear(ids):
        return None
    obj, pts = board.matchImagePoints(corners, ids)
    obj = obj.reshape(-1, 3).astype(np.float64)
    pts = pts.reshape(-1, 2).astype(np.float64)
    ok, rvec, tvec = cv2.solvePnP(obj, pts, K, dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        return None
    rvec, tvec = cv2.solvePnPRefineLM(obj, pts, K, dist, rvec, tvec)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
    rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - pts) ** 2, axis=1))))
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(rvec)[0]
    T[:3, 3] = tvec.ravel()
    if T[2, 3] <= 0:                                     # board behind the camera: not real
        return None
    return BoardPose(T, int(len(ids)), rms, ids.ravel().astype(np.int64))
