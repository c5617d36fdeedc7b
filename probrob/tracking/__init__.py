"""probrob.tracking: multi-view Rao-Blackwellised particle filter over object pose.

After L. Naik, T. M. Iversen, A. Kramberger, J. Wilm, N. Krueger, "Multi-view object pose
distribution tracking for pre-grasp planning on mobile robots", ICRA 2022, which extends
PoseRBPF (X. Deng, A. Mousavian, Y. Xiang, F. Xia, T. Bretl, D. Fox, "PoseRBPF: A
Rao-Blackwellized particle filter for 6-D object pose tracking", T-RO 37(5), 2021).

This package is pure (numpy, scipy, scikit-learn, OpenCV): no pybullet, no matplotlib.

Layers:

* :mod:`~probrob.tracking.rotations` -- the 5 degree elevation x azimuth x in-plane grid
  over SO(3) (191,808 rotations; 15 degrees for CI), :func:`rotate_crop`
* :mod:`~probrob.tracking.encoder` -- :class:`PCAEncoder`, :class:`DenoisingAutoencoder`
  (scikit-learn MLP, bottleneck embedding), :class:`CropAugmenter`
* :mod:`~probrob.tracking.codebook` -- :class:`Codebook` (cached ``.npz``), :func:`build_codebook`
* :mod:`~probrob.tracking.crops` -- crops about projected particles (OpenCV)
* :mod:`~probrob.tracking.kernels` -- the equations as pure functions (likelihood, fusion,
  blur, resampling, transform chains, initial mixture); :mod:`~probrob.tracking.expectations`
  -- the Henze-Zirkler switched expectations and the temporal fusion (re-exported)
* :mod:`~probrob.tracking.observations` -- :class:`CameraView`, :class:`MultiViewObservation`,
  :class:`CameraMotion`, :class:`TranslationPrior` (``from_detections``, ``from_pixels``)
* :mod:`~probrob.tracking.belief`, :mod:`~probrob.tracking.rbpf` -- :class:`RBPFBelief`,
  :class:`MultiViewRBPF` (single view: ``cameras=("robot",)``), the filter's equations;
  :class:`LikelihoodUnderflowError` when no particle explains an observation
* :mod:`~probrob.tracking.engine` -- how the filter runs fast (threads, cached lookups,
  recycled buffers, the kernel path), behind it
* :mod:`~probrob.tracking.entropy`, :mod:`~probrob.tracking.expected_entropy`,
  :mod:`~probrob.tracking.nbv` -- the belief's entropy, its expectation after a camera move,
  and the next-best view (and its baselines) as Policies
* :mod:`~probrob.tracking.synthetic` -- a point object rendered by numpy, for tests
* :mod:`~probrob.tracking.bench` -- one filter step against the float32 matmul rate
"""

from probrob.core.errors import LikelihoodUnderflowError
from probrob.tracking.belief import RBPFBelief
from probrob.tracking.codebook import Codebook, build_codebook, codebook_path, inplane_crops
from probrob.tracking.encoder import CropAugmenter, DenoisingAutoencoder, PCAEncoder
from probrob.tracking.observations import (CameraMotion, CameraView, MultiViewObservation,
                                           TranslationPrior)
from probrob.tracking.rbpf import MultiViewRBPF
from probrob.tracking.rotations import COARSE_GRID, FULL_GRID, RotationGrid, rotate_crop

__all__ = [
    "RBPFBelief", "Codebook", "build_codebook", "codebook_path", "inplane_crops", "CropAugmenter",
    "DenoisingAutoencoder", "PCAEncoder", "CameraMotion", "CameraView", "MultiViewObservation",
    "TranslationPrior", "MultiViewRBPF", "LikelihoodUnderflowError", "COARSE_GRID", "FULL_GRID",
    "RotationGrid", "rotate_crop",
]
