"""Recorded episodes: write a comparison's episodes to files, score estimators on them later.

>>> from probrob.recordings import record, compare_recorded          # doctest: +SKIP
>>> record("corridor", "rec/corridor", runs=3, seed=0, fast=True)    # doctest: +SKIP
>>> doc = compare_recorded("corridor", "rec/corridor")               # doctest: +SKIP

The layout (JSON and ``.npz`` / PNG, no pickles) is in :mod:`probrob.recordings.layout`
and ``docs/your_own_data.md``. Replaying imports neither pybullet nor ``probrob.sim``. The
next-best-view comparison, closed-loop but with one choice among a few moves per run, is
recorded with every candidate move's view (:mod:`probrob.recordings.nbv`). Small recordings
of every lecture's comparison ship with the package (:func:`shipped`), so that the notebooks
run without PyBullet.
"""

from probrob.recordings.codec import RecordingError
from probrob.recordings.models import ModelRecorder, ReplayScenario
from probrob.recordings.record import record
from probrob.recordings.playback import EpisodePlayback
from probrob.recordings.replay import Recording, compare_recorded
from probrob.recordings.shipped import shipped

__all__ = ["RecordingError", "ModelRecorder", "ReplayScenario", "record", "Recording",
           "compare_recorded", "shipped", "EpisodePlayback"]
