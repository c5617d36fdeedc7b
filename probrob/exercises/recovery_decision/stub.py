"""Exercise recovery_decision: is the pose reliable enough to grasp the workpiece?

In *Vision-based handling with a mobile robot* (Blessing, Lanser & Zierl,
"Structure of the error-handling unit", Figs. 2 and 7) every image goes two ways: the object
recognition unit localises the workpiece in it, and the fault-detection indicators analyse
the image itself. "Based on the results of all indicators analyzing the current image as
well as the result and confidence of the localization, a decision is made, whether the
results are reliable enough to grasp the object." Only a reliable pose goes to the grasp
planner; otherwise the list of detected faults goes to the recovery planner, which picks the
recovery operators (move the camera, adapt the exposure or focus, next hypothesis, ...).
Detecting the failure before acting on it is what Thrun, Burgard & Fox (*Probabilistic
Robotics*, 2005, sec. 8.3.5, recovery from failures) ask of any localiser: a wrong estimate
held with confidence is worse than none.

Write ``decide(obs, th)`` for an ``Observation`` (``probrob.recovery.planner``): ``obs.image``
(the image, possibly a bad one), ``obs.localisation`` (a ``Localisation``: ``status``,
``ok``, ``pose``, ``message``, ...) and ``obs.context`` (an ``IndicatorContext``: image size,
expected region and distance). The rules, in this order:

1. ``indicators = run_indicators(obs.image, obs.localisation, obs.context, th)``
   (``probrob.recovery.indicators``): the image check first, then reflection, blur,
   contrast, wrong image part, hidden object, distance, pose stability and ambiguity; a bad
   image gives the image check alone. ``faults`` are the ``fault`` of every faulty result,
   in that order.
2. ``image_problem = check_image(obs.image, obs.context.image_size).problem``
   (``probrob.recovery.images``): why a bad image is bad (``ImageProblem.NONE`` if it is
   good); the planner needs it (black: more exposure; saturated: less; broken: report).
3. If the localisation's status is ``LocalisationStatus.UNCALIBRATED`` (there is no camera
   matrix), ``FaultKind.UNCALIBRATED`` goes **first** in ``faults``. Otherwise, if the
   localisation did not verify a pose (``not obs.localisation.ok``) and the image is not
   bad (``FaultKind.BAD_IMAGE`` not among the faults), ``FaultKind.NOT_RECOGNISED`` goes
   **last**: a recognition that failed on a good image is a fault of its own.
4. ``reliable`` is True exactly when ``faults`` is empty: every indicator passes **and** the
   localisation verified a pose.
5. ``message``: ``"reliable"`` if reliable; else the messages of the faulty indicators
   joined by ``"; "``, or the localisation's message if no indicator is faulty.

Return ``Decision(reliable, tuple(faults), indicators, image_problem, message)``
(``probrob.recovery.planner.Decision``, a frozen dataclass). Nothing in ``obs`` may change.
Use the helpers named above; do not import the library's ``decide``: it is what the tests
compare you with.

The recovery estimator (``probrob.recovery.estimator.RecoveryEstimator.update``) calls this
after every image; with your function in place of the library's the closed loop would
behave the same.

What the tests check
--------------------
* agreement with ``probrob.recovery.planner.decide`` (reliable, faults and their order,
  indicators, image problem, message) on observations of the synthetic perception
  (``probrob.recovery.synthetic``) with and without injected faults;
* the faults are exactly the faulty indicators, computed one by one, plus the localisation's;
* reliable iff no fault; never reliable without a verified pose, even on a clean image;
* an uncalibrated camera puts UNCALIBRATED first; a bad image gives BAD_IMAGE alone with its
  problem (black, saturated, NaN, wrong size) and no NOT_RECOGNISED;
* the thresholds ``th`` are used (stricter ones flag a clean image, looser ones pass a dim one);
* the result is a ``Decision``; the observation is not modified.

Run ``probrob exercise check recovery_decision DIR`` to grade your file
``DIR/recovery_decision.py``.
"""

from probrob.recovery.images import ImageProblem, check_image  # noqa: F401
from probrob.recovery.indicators import FaultKind, Thresholds, run_indicators  # noqa: F401
from probrob.recovery.localisation import LocalisationStatus  # noqa: F401
from probrob.recovery.planner import Decision, Observation  # noqa: F401


def decide(obs, th=Thresholds()):
    """The decision module: reliable enough to grasp, or the detected faults.

    Parameters
    ----------
    obs : Observation
        ``image``, ``localisation`` (Localisation) and ``context`` (IndicatorContext).
    th : Thresholds
        The thresholds of every indicator.

    Returns
    -------
    Decision
        ``reliable``, ``faults`` (tuple of FaultKind), ``indicators`` (tuple of
        IndicatorResult), ``image_problem`` (ImageProblem) and ``message``.
    """
    raise NotImplementedError("write decide (see the module docstring)")
