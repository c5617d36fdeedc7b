"""Object recognition: associations of image and model lines, ranked view hypotheses.

(Blessing, Lanser, Zierl, sec. 2, "Object Recognition".) An association is a quadruple
(I_j, M_i, v, c_a): image line j, model line i of the 2-D view v and a confidence. Here
c_a is a geometric comparison after the view has been brought onto the image by a 2-D
similarity (scale s, rotation theta, shift tau) in normalised image coordinates
(``x = K^-1 [u, v, 1]'``):

    x_image = s R(theta) x_view + tau,
    s = r_image / r_view,  tau = c_image - s R(theta) c_view,

with c the length-weighted centroid of the line midpoints and
r^2 = sum_i L_i (|m_i - c|^2 + L_i^2 / 12) / sum_i L_i their spread (the mean squared
distance of all points on the lines). theta is searched on a grid. c and r are first
those of all image lines and all view lines; then (``realign_iterations`` times) those of
the lines of the current labeling only, on both sides, with theta searched within one grid
step, kept while c_i grows: a view edge the image lacks (a dark side face against a dark
floor shows no outline) or an image line the view lacks no longer shifts the alignment. The
same is done over each connected group of image lines (:func:`line_groups`: endpoints within
``group_gap_px``), so that a clutter line elsewhere in the image does not move the starting
centroid and spread either: the normalisation is over the lines of the object's region, and
c_i's image term over that group's lines. Then

    c_a = exp(-|m_i - m_j|^2 / (2 sigma_m^2 r^2) - dphi_ij^2 / (2 sigma_phi^2)) sqrt(min(L_i, L_j) / max(L_i, L_j)).

A hypothesis (object, A_i, v_i, c_i) takes the one-to-one labeling A_i of highest total
confidence (``scipy.optimize.linear_sum_assignment``) among associations with
c_a >= ``min_confidence``; its confidence c_i is the geometric mean of the confidence-
weighted fraction of model line length mapped (the paper's "percentage of mapped model
features") and the same fraction of image line length explained (so that a view showing
only part of the object cannot explain a whole image). Hypotheses are ranked by c_i; near
duplicates (neighbouring views, rotation within ``duplicate_angle_deg`` up to a symmetry of
the solid, :func:`~probrob.recovery.models.symmetry_rotations`) are dropped, so a box's
half-turned twin does not take a place in the list that the verification works through.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment
from scipy.sparse.csgraph import connected_components
from scipy.spatial.transform import Rotation

from probrob.geometry.camera import pixel_rays
from probrob.recovery.models import PolyhedralModel, symmetry_rotations
from probrob.recovery.recognition_jit import confidences_at, max_confidences_views
from probrob.recovery.views import ModelView, model_views

__all__ = ["Interpretation", "Association", "Hypothesis", "ViewModel", "build_view_model",
           "normalise_lines", "to_normalised", "line_groups", "generate_hypotheses"]


@dataclass(frozen=True)
class Interpretation:
    """Parameters of the image interpretation (the ADAPT_INTERPRETATION operator changes them).

    Attributes
    ----------
    sigma_midpoint : float
        Midpoint tolerance, in units of the spread r.
    sigma_angle_deg : float
    min_confidence : float
        Least c_a of an association.
    roll_step_deg : float
        Grid of the in-plane rotation theta.
    max_hypotheses : int
    duplicate_angle_deg : float
        Hypotheses whose rough rotations differ by less (up to a symmetry of the solid)
        are one hypothesis: the better one is kept.
    realign_iterations : int
        Rounds of re-normalising over the labelled lines only (see the module docstring);
        0: the whole image and the whole view, once.
    group_gap_px : float
        Image lines whose endpoints come within this distance (pixels) are one group (an
        object's edges meet at its corners); 0: no groups, all lines only.
    max_groups : int
        Besides all lines, the longest groups (of at least 3 lines) each matched on their
        own when there is more than one (a clutter line elsewhere in the image).
    """

    sigma_midpoint: float = 0.12
    sigma_angle_deg: float = 6.0
    min_confidence: float = 0.2
    roll_step_deg: float = 5.0
    max_hypotheses: int = 8
    duplicate_angle_deg: float = 20.0
    realign_iterations: int = 2
    group_gap_px: float = 12.0
    max_groups: int = 3

    def __post_init__(self):
        for name in ("sigma_midpoint", "sigma_angle_deg", "roll_step_deg", "duplicate_angle_deg"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: expected > 0, got {getattr(self, name)!r}")
        if not (np.isfinite(self.group_gap_px) and self.group_gap_px >= 0):
            raise ValueError(f"group_gap_px: expected a finite number >= 0, got {self.group_gap_px!r}")
        if int(self.max_groups) != self.max_groups or self.max_groups < 0:
            raise ValueError(f"max_groups: expected an integer >= 0, got {self.max_groups!r}")
        if not 0 <= self.min_confidence < 1:
            raise ValueError(f"min_confidence: expected in [0, 1), got {self.min_confidence!r}")
        for name in ("max_hypotheses", "realign_iterations"):
            v, least = getattr(self, name), 1 if name == "max_hypotheses" else 0
            if int(v) != v or v < least:
                raise ValueError(f"{name}: expected an integer >= {least}, got {v!r}")


@dataclass(frozen=True)
class Association:
    """(I_j, M_i, v, c_a): image line, model edge, view and confidence."""

    image_line: int
    model_edge: int
    view: int
    confidence: float


@dataclass(frozen=True)
class Hypothesis:
    """A view hypothesis with its labeling and the rough pose it implies.

    Attributes
    ----------
    object_name : str
    view : int
        Triangle of the Gaussian sphere.
    roll_deg : float
        In-plane rotation theta of the view.
    scale : float
        s = r_image / r_view (distance = reference distance / s).
    confidence : float
        c_i in [0, 1].
    associations : tuple of Association
    T_camera_object : ndarray of shape (4, 4)
        The rough pose (to be refined by :mod:`probrob.recovery.pose`).
    """

    object_name: str
    view: int
    roll_deg: float
    scale: float
    confidence: float
    associations: tuple[Association, ...]
    T_camera_object: NDArray[np.float64]


@dataclass(frozen=True)
class ViewModel:
    """A model with its normalised views, ready for matching (built once, offline).

    ``symmetries`` are the solid's rotations onto itself
    (:func:`~probrob.recovery.models.symmetry_rotations`, computed when not given).
    """

    model: PolyhedralModel
    views: tuple[ModelView, ...]
    reference_distance: float
    symmetries: NDArray[np.float64] | None = None

    def __post_init__(self):
        if self.symmetries is None:
            object.__setattr__(self, "symmetries", symmetry_rotations(self.model))


def build_view_model(model: PolyhedralModel, *, subdivisions: int = 2,
                     upper_hemisphere: bool = True) -> ViewModel:
    """The offline model generation: up to 20 * 4^s views (see :func:`model_views`)."""
    D = 8.0 * model.radius
    return ViewModel(model, model_views(model, subdivisions=subdivisions, distance=D,
                                        upper_hemisphere=upper_hemisphere), D)


def to_normalised(lines: ArrayLike, K: ArrayLike) -> NDArray[np.float64]:
    """Pixels to normalised image coordinates ``K^-1 [u, v, 1]'``, shape (n, 2, 2)."""
    x = pixel_rays(K, np.asarray(lines, np.float64).reshape(-1, 2))
    return (x[:, :2] / x[:, 2:]).reshape(-1, 2, 2)


def normalise_lines(lines: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Centroid c and spread r of segments (see the module docstring); returns (mid - c) / r too.

    Returns
    -------
    midpoints : ndarray of shape (n, 2)
        ``(m_i - c) / r``.
    c : ndarray of shape (2,)
    r : float
    """
    L = np.linalg.norm(lines[:, 1] - lines[:, 0], axis=1)
    m = lines.mean(axis=1)
    w = L / L.sum()
    c = w @ m
    r = float(np.sqrt(w @ (np.sum((m - c) ** 2, axis=1) + L ** 2 / 12)))
    return (m - c) / r, c, r


def _angles(lines):
    d = lines[:, 1] - lines[:, 0]
    return np.arctan2(d[:, 1], d[:, 0])


def _frame(lines: NDArray[np.float64], subset=None) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """``(mid, length, c, r)``: (m - c) / r of shape (n, 2) and |line| / r of shape (n,) of
    all ``lines``, with the centroid c and spread r of the lines in ``subset`` (default all)."""
    _, c, r = normalise_lines(lines if subset is None else lines[subset])
    return (lines.mean(axis=1) - c) / r, np.linalg.norm(lines[:, 1] - lines[:, 0], axis=1) / r, c, r


def _confidences(v_mid, v_phi, v_len, img_mid, img_phi, img_len, theta, p: Interpretation):
    """c_a for every rotation theta (t,), model line (m,) and image line (n,): shape (t, m, n)."""
    c, s = np.cos(theta), np.sin(theta)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)           # (t, 2, 2)
    m_rot = np.einsum("tij,mj->tmi", rot, v_mid)                                 # R(theta) m_i
    d2 = np.sum((m_rot[:, :, None, :] - img_mid[None, None]) ** 2, axis=-1)
    dphi = (v_phi[None, :, None] + theta[:, None, None] - img_phi[None, None, :] + np.pi / 2) % np.pi - np.pi / 2
    lr = np.sqrt(np.minimum(v_len[:, None], img_len[None]) / np.maximum(v_len[:, None], img_len[None]))
    ca = np.exp(-d2 / (2 * p.sigma_midpoint ** 2) - dphi ** 2 / (2 * np.radians(p.sigma_angle_deg) ** 2))
    return ca * lr[None]


def _quick(ca, v_len):
    """The rotations' scores: sum over model lines of length x best c_a, shape (..., t)."""
    return (ca.max(axis=-1) * v_len[..., None, :]).sum(axis=-1)                 # best image line each


def _labeling(ca, v_len, img_len, v_len_all, img_len_all, p: Interpretation, best=None):
    """Best theta of ``ca`` (t, m, n), its one-to-one labeling and the confidence c_i.

    ``v_len_all``, ``img_len_all``: the raw lengths the coverages are fractions of.
    ``best``: ``(t, ca[t])`` when already known (then ``ca`` is not used).
    Returns (t, rows, cols, c_a of the pairs, c_i).
    """
    t, ca_t = best if best is not None else (int(np.argmax(_quick(ca, v_len))), None)
    ca_t = ca[t] if ca_t is None else ca_t
    cost = np.where(ca_t >= p.min_confidence, ca_t, 0.0)
    rows, cols = linear_sum_assignment(-cost)                                   # one-to-one labeling
    keep = cost[rows, cols] > 0
    rows, cols = rows[keep], cols[keep]
    model_cov = (cost[rows, cols] * v_len_all[rows]).sum() / v_len_all.sum()
    image_cov = (cost[rows, cols] * img_len_all[cols]).sum() / img_len_all.sum()
    return t, rows, cols, cost[rows, cols], float(np.sqrt(model_cov * image_cov))


def _view_terms(view: ModelView):
    """What :func:`_match_view` needs of a view whatever the image: raw lengths, angles and
    the frame over all its lines (computed once per view, not once per image line group)."""
    return (np.linalg.norm(view.lines[:, 1] - view.lines[:, 0], axis=1), _angles(view.lines),
            _frame(view.lines))


def _match_view(view: ModelView, view_terms, lines, img_phi, img_raw, img_frame, theta,
                p: Interpretation, first=None):
    """One view against the image: (c_i, theta, scale, c_image, c_view, rows, cols, c_a).

    First both sides are normalised over all their lines (``view_terms`` from
    :func:`_view_terms`, ``img_frame = _frame(lines)``, both shared by every call on the same
    view / image lines); then, ``p.realign_iterations`` times, over the lines of the current
    labeling only (theta searched within one grid step of the current one), kept while c_i
    grows. ``first``: the first pass's best rotation and its c_a, ``(t, ca[t])``, when
    computed already (:func:`_first_pass`).
    """
    v_raw, v_phi, (v_mid, v_len, c_v, r_v) = view_terms
    i_mid, i_len, c_i, r_i = img_frame
    ca = None if first is not None else _confidences(v_mid, v_phi, v_len, i_mid, img_phi, i_len, theta, p)
    t, rows, cols, cas, conf = _labeling(ca, v_len, i_len, v_raw, img_raw, p, first)
    best = (conf, float(theta[t]), r_i / r_v, c_i, c_v, rows, cols, cas)
    step = np.radians(p.roll_step_deg)
    for _ in range(int(p.realign_iterations)):
        rows, cols = best[5], best[6]
        if len(rows) < 3:
            break
        v_mid, v_len, c_v, r_v = _frame(view.lines, rows)
        i_mid, i_len, c_i, r_i = _frame(lines, cols)
        local = best[1] + np.linspace(-step, step, 5)
        t, rows, cols, cas, conf = _labeling(_confidences(v_mid, v_phi, v_len, i_mid, img_phi, i_len, local, p),
                                             v_len, i_len, v_raw, img_raw, p)
        if conf <= best[0] + 1e-9:
            break
        best = (conf, float(local[t]), r_i / r_v, c_i, c_v, rows, cols, cas)
    return best


def line_groups(lines: ArrayLike, gap_px: float, max_groups: int = 3) -> list[NDArray[np.int64]]:
    """Index sets of image lines to match: all lines first, then the connected groups.

    Two segments are connected when an endpoint of one lies within ``gap_px`` of an
    endpoint of the other; the connected components of at least three lines (the longest
    ``max_groups`` by total length) follow all lines when there is more than one component.
    The view is then normalised over the lines of the object's region rather than over a
    whole image with clutter elsewhere.

    Parameters
    ----------
    lines : array_like of shape (n, 2, 2)
        Pixels.
    gap_px : float
        0: all lines only.
    max_groups : int

    Returns
    -------
    list of ndarray of int
    """
    L = np.asarray(lines, np.float64).reshape(-1, 2, 2)
    everything = [np.arange(len(L))]
    if gap_px <= 0 or max_groups < 1 or len(L) < 4:
        return everything
    d = np.linalg.norm(L[:, None, :, None, :] - L[None, :, None, :, :], axis=-1).min(axis=(2, 3))
    n, label = connected_components(d <= gap_px, directed=False)
    if n < 2:
        return everything
    length = np.linalg.norm(L[:, 1] - L[:, 0], axis=1)
    comps = [np.flatnonzero(label == k) for k in range(n)]
    comps = sorted((c for c in comps if len(c) >= 3), key=lambda c: -length[c].sum())
    return everything + comps[:int(max_groups)]


def _first_pass(n_views: int, batches, img_frame, img_phi, theta, p: Interpretation):
    """Every view's best rotation t and its c_a (m, n), as :func:`_labeling` finds them from
    :func:`_confidences`, for all views in a few compiled calls: the largest c_a of every
    (view, theta, model line) (:func:`~probrob.recovery.recognition_jit.max_confidences_views`),
    the rotations' scores and their first maximum by numpy as before, then c_a at the best
    rotation only (:func:`~probrob.recovery.recognition_jit.confidences_at`). Bit-identical.
    """
    s2 = (2 * p.sigma_midpoint ** 2, 2 * np.radians(p.sigma_angle_deg) ** 2)
    out = [None] * n_views
    for members, v_mid, v_phi, v_len in batches:
        best = max_confidences_views(v_mid, v_phi, v_len, img_frame[0], img_phi, img_frame[1], theta, *s2)
        t = np.argmax((best * v_len[:, None, :]).sum(axis=-1), axis=1)     # _quick, per view
        ca = confidences_at(v_mid, v_phi, v_len, img_frame[0], img_phi, img_frame[1], theta[t], *s2)
        for i, tv, c in zip(members, t, ca):
            out[i] = (int(tv), c)
    return out


def _view_batches(views):
    """The views grouped by their number of lines: (indices, v_mid, v_phi, v_len) stacked."""
    by_m: dict[int, list[int]] = {}
    for i, (view, _) in enumerate(views):
        by_m.setdefault(len(view.lines), []).append(i)
    out = []
    for members in by_m.values():
        terms = [views[i][1] for i in members]
        out.append((members, np.stack([t[2][0] for t in terms]), np.stack([t[1] for t in terms]),
                    np.stack([t[2][1] for t in terms])))
    return out


def _prepared(view_model: ViewModel):
    """The views with at least three lines, their :func:`_view_terms` and their batches
    (:func:`_view_batches`): the same for every image, computed once per view model."""
    cached = view_model.__dict__.get("_prepared")
    if cached is None:
        views = [(view, _view_terms(view)) for view in view_model.views if len(view.lines) >= 3]
        cached = (views, _view_batches(views))
        object.__setattr__(view_model, "_prepared", cached)        # not a field: eq, repr unchanged
    return cached


#: the trace formula's angle is trusted this far (rad) from the threshold (its error on
#: orthonormal products is about 1e-8 near 0 and pi, far less elsewhere)
_ANGLE_MARGIN = 1e-6


def _duplicate(R_hyps, Rb, symmetries, max_angle: float) -> bool:
    """``any(_same_up_to_symmetry(Ra, Rb, symmetries, max_angle) for Ra in R_hyps)``.

    The angles of all pairs at once from the trace, ``cos = (tr(R_a (R_b S)') - 1) / 2``;
    only a hypothesis within :data:`_ANGLE_MARGIN` of the threshold is decided by
    :func:`_same_up_to_symmetry` itself, so the answer is the same.
    """
    if len(R_hyps) == 0:
        return False
    RbS = Rb @ symmetries                                                       # (s, 3, 3)
    tr = np.einsum("hij,sij->hs", R_hyps, RbS)
    angle = np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0)).min(axis=1)
    if np.any(angle < max_angle - _ANGLE_MARGIN):
        return True
    return any(_same_up_to_symmetry(R_hyps[k], Rb, symmetries, max_angle)
               for k in np.flatnonzero(angle <= max_angle + _ANGLE_MARGIN))


def _same_up_to_symmetry(Ra, Rb, symmetries, max_angle: float) -> bool:
    """Whether rotation ``Ra`` is within ``max_angle`` (rad) of ``Rb S`` for a symmetry S."""
    return bool(np.min(Rotation.from_matrix(Ra @ np.swapaxes(Rb @ symmetries, 1, 2)).magnitude()) < max_angle)


def generate_hypotheses(image_lines: ArrayLike, K: ArrayLike, view_model: ViewModel,
                        params: Interpretation = Interpretation()) -> tuple[Hypothesis, ...]:
    """Ranked hypotheses (best first) for the image lines.

    Parameters
    ----------
    image_lines : array_like of shape (n, 2, 2)
        Segments in pixels (undistorted image).
    K : array_like of shape (3, 3)
    view_model : ViewModel
    params : Interpretation

    Returns
    -------
    tuple of Hypothesis
        At most ``params.max_hypotheses``, by decreasing confidence; empty when there are
        fewer than three image lines. Symmetric equivalents count as duplicates.

    Examples
    --------
    >>> from probrob.recovery.models import wedge
    >>> vm = build_view_model(wedge())
    >>> K = np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]])
    >>> v = vm.views[10]
    >>> T = v.T_camera_object
    >>> from probrob.recovery.views import project_edges, visible_edges
    >>> lines = project_edges(visible_edges(vm.model, T)[0], T, K)
    >>> hyps = generate_hypotheses(lines, K, vm)
    >>> hyps[0].confidence > 0.9
    True
    """
    pixels = np.asarray(image_lines, np.float64).reshape(-1, 2, 2)
    lines = to_normalised(pixels, K)
    if len(lines) < 3:
        return ()
    img_phi = _angles(lines)
    img_raw = np.linalg.norm(lines[:, 1] - lines[:, 0], axis=1)
    theta = np.radians(np.arange(0.0, 360.0, params.roll_step_deg))
    candidates = []
    views, batches = _prepared(view_model)
    for group in line_groups(pixels, params.group_gap_px, params.max_groups):
        g_lines = lines[group]
        g_frame = _frame(g_lines)
        first = _first_pass(len(views), batches, g_frame, img_phi[group], theta, params)
        for (view, terms), f in zip(views, first):
            conf, th, scale, c_img, c_view, rows, cols, cas = _match_view(
                view, terms, g_lines, img_phi[group], img_raw[group], g_frame, theta, params, f)
            candidates.append((view, (conf, th, scale, c_img, c_view, rows, group[cols], cas)))
    candidates.sort(key=lambda c: -c[1][0])
    out: list[Hypothesis] = []
    max_angle = np.radians(params.duplicate_angle_deg)
    for view, (conf, th, scale, c_img, c_view, rows, cols, cas) in candidates:
        T = _rough_pose(view_model, view, th, scale, c_img, c_view)
        if _duplicate(np.array([h.T_camera_object[:3, :3] for h in out]), T[:3, :3], view_model.symmetries,
                      max_angle):
            continue
        assoc = tuple(Association(int(j), int(view.edge_index[i]), view.index, float(a))
                      for i, j, a in zip(rows, cols, cas))
        out.append(Hypothesis(view_model.model.name, view.index, float(np.degrees(th)), float(scale),
                              conf, assoc, T))
        if len(out) >= params.max_hypotheses:
            break
    return tuple(out)


def _rough_pose(vm: ViewModel, view: ModelView, theta: float, scale: float, c_img, c_view) -> NDArray[np.float64]:
    """T = Rz(theta) T_view, moved to distance D_ref / s along the ray through tau.

    The view's centroid c_view maps to c_image, so the object centre (at the origin of the
    view) maps to tau = c_image - s R(theta) c_view; its camera point is D (tau, 1).
    """
    c, s = np.cos(theta), np.sin(theta)
    R2 = np.array([[c, -s], [s, c]])
    tau = c_img - scale * R2 @ c_view
    Rz = np.eye(3)
    Rz[:2, :2] = R2
    R = Rz @ view.T_camera_object[:3, :3]
    D = vm.reference_distance / scale
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = D * np.array([tau[0], tau[1], 1.0]) - R @ vm.model.centre
    return T
