"""Exercise blur_indicator: is the image of the workpiece sharp enough to be interpreted?

*Vision-based handling with a mobile robot* (Blessing, Lanser & Zierl,
"Error-Handling", Figs. 6 and 7) checks every image with low-level **fault indicators**
before the pose found in it is trusted; one of the faults of Fig. 6 is *blurredness* (the
camera focused at the wrong distance). A blurred image loses the edges the line extraction
needs, so the recognition either fails or, worse, fits a wrong pose to the few edges left.
The indicator measures the sharpness of the grey image g in the region where the object is
expected, and flags the image when the sharpness is below a threshold; the recovery planner
then sweeps the focus. Thrun, Burgard & Fox (*Probabilistic Robotics*, 2005, sec. 6.3.1)
model sensor failures as one component of the measurement model; an indicator instead
*detects* the failure, so that the estimate made from that image is not used at all.

Write ``blur_indicator(image, ctx, th, measure)``:

1. **Check the image** with ``probrob.recovery.images.check_image(image, size)``, ``size``
   being ``ctx.image_size`` (None without a context). If it is not ok (not an array, wrong
   shape, dtype or size, NaN, black, saturated), return
   ``IndicatorResult(FaultKind.BAD_IMAGE, nan, threshold, True, message)``: a verdict, not
   an exception. Convert a good image to uint8 grey with ``probrob.recovery.images.as_grey``.
2. **Cut out the expected region** ``ctx.expected_region = (x, y, width, height)`` (pixels),
   clipped to the image: ``g[max(y, 0):min(y + height, H), max(x, 0):min(x + width, W)]``. If
   the clipped region is less than 3 pixels wide or high, or there is no region (or no
   context), use the whole image.
3. **Measure** the sharpness of the region, as a float, with ``f = g.astype(float)``:

   * ``BlurMeasure.LAPLACIAN_VARIANCE``: the normalised variance of the Laplacian,

         lap(u, v) = f(u-1, v) + f(u+1, v) + f(u, v-1) + f(u, v+1) - 4 f(u, v)
         value     = var(lap) / var(f)

     with lap over the inner pixels only (no border row or column) and var(f) over the
     whole region (``cv2.Laplacian(f, cv2.CV_64F, ksize=1)`` is this stencil);
   * ``BlurMeasure.GRADIENT_ENERGY``: ``mean(gx^2 + gy^2) / var(f)`` with the central
     differences ``gx = (f(u+1, v) - f(u-1, v)) / 2``, ``gy = (f(u, v+1) - f(u, v-1)) / 2``
     over the inner pixels (u is the column, v the row);
   * ``BlurMeasure.EDGE_SHARPNESS``: at the strong edge pixels, how steep the edge is for
     its height. With ``|grad|`` the magnitude hypot(gx, gy) of the central differences
     above (inner pixels) and ``range`` the local range max - min of g in the 11 x 11
     window around each pixel (``cv2.dilate(g, ones) - cv2.erode(g, ones)`` on the uint8
     region, then its inner pixels), the strong pixels are those with
     ``|grad| >= max(0.5 * percentile(|grad|, 99.5), 4.0)`` and ``range > 0``; the value is
     ``median(|grad| / range)`` over them (0.0 if there are none). A sharp step gives about
     0.5, a step blurred by a Gaussian of sigma > 1 px about ``1 / (sigma sqrt(2 pi))``.

   The two normalised measures are 0.0 when ``var(f) <= 1e-9`` (a flat region).
4. **Decide**: the threshold is ``th.min_sharpness`` (Laplacian), ``th.min_gradient_energy``
   (gradient) or ``th.min_edge_sharpness`` (edge); the image is faulty when
   ``value < threshold``. Return ``IndicatorResult(FaultKind.BLUR, value, threshold, faulty,
   message)``; the message is one line of your choice.

A ``measure`` that is not a ``BlurMeasure`` raises ``ValueError`` (before anything else).
The image must not be changed. Use numpy, scipy and OpenCV as you like, and the helpers named
above; do not import the library's ``blur_indicator``, ``laplacian_variance``,
``gradient_energy`` or ``edge_sharpness``: those are what the tests compare you with.

Why three measures? All fall as the blur grows. Dividing by var(f) makes the first two
independent of the exposure gain, but they still fall when the part fills less of the
region (more flat background) and the Laplacian levels off at the noise floor
(about 20 sigma_noise^2 / var f) once the edges are gone. The edge sharpness measures the
edge width itself, so it is the default of this exercise. (The library's own default,
``EDGE_STEP`` in ``probrob.recovery.indicators``, divides by the height of each edge's own
step instead of an 11 x 11 window, for scenes where a window spans more than one step.)

What the tests check
--------------------
* agreement with ``probrob.recovery.indicators.blur_indicator`` (value, threshold, verdict)
  on rendered workpieces at several defocus levels, for every measure;
* the Laplacian against OpenCV and ``scipy.ndimage.laplace``, the gradient against
  ``np.gradient``, the local range against ``scipy.ndimage`` max/min filters;
* every measure falls as the Gaussian blur grows; a sharp image passes, a blurred one is
  faulty; ``value < threshold`` is the verdict and ``threshold`` comes from ``th``;
* only the expected region counts; a grey and a BGR image of the same scene agree; the
  normalised measures ignore the exposure gain; a flat region gives 0 and is faulty;
* bad images (black, saturated, NaN, wrong size, wrong shape, not an array) give a faulty
  BAD_IMAGE result with a NaN value, never an exception; a wrong ``measure`` raises
  ``ValueError``; the image is not modified.

Run ``probrob exercise check blur_indicator DIR`` to grade your file ``DIR/blur_indicator.py``.
"""

import cv2  # noqa: F401  (cv2.Laplacian, cv2.dilate, cv2.erode)
import numpy as np  # noqa: F401

from probrob.recovery.images import as_grey, check_image  # noqa: F401
from probrob.recovery.indicators import BlurMeasure, FaultKind, IndicatorContext, IndicatorResult, Thresholds  # noqa: F401


def blur_indicator(image, ctx=None, th=Thresholds(), measure=BlurMeasure.EDGE_SHARPNESS):
    """The blur indicator: sharpness of the expected region against its threshold.

    Parameters
    ----------
    image : ndarray of shape (height, width) or (height, width, 3)
        Grey or BGR image, uint8 (or uint16, or float in [0, 255]).
    ctx : IndicatorContext or None
        ``image_size`` (width, height) and ``expected_region`` (x, y, width, height) in
        pixels, or None for the whole image of any size.
    th : Thresholds
        ``min_sharpness``, ``min_gradient_energy`` and ``min_edge_sharpness`` are used.
    measure : BlurMeasure

    Returns
    -------
    IndicatorResult
        ``fault`` BLUR (BAD_IMAGE for a bad image), ``value``, ``threshold``,
        ``faulty = value < threshold`` and a one-line ``message``.

    Raises
    ------
    ValueError
        If ``measure`` is not a ``BlurMeasure``.
    """
    raise NotImplementedError("write blur_indicator (see the module docstring)")
