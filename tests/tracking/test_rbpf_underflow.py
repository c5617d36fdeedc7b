"""An observation no particle explains: LikelihoodUnderflowError, and the filter's own retry
with a wider likelihood (``underflow_widening``) against the retry the comparison used to
wrap around the filter.

The episode: a codebook whose embedding is the bin's azimuth on a circle, (cos a, sin a, 0),
and an encoder that reads an angle phi from the crop's brightness. Two frames at phi = 0
concentrate every histogram near azimuth 0 (histogram_floor = 0: the far side keeps no
mass); a frame at phi = pi then disagrees with every particle by more than the likelihood
floor (e^-60) at sigma and 2 sigma, but not at 4 sigma: widened. A frame whose embedding
is orthogonal to the codebook's plane (best similarity 0) underflows at every width:
skipped.
"""

import numpy as np
import pytest

from probrob.core import LikelihoodUnderflowError
from probrob.tracking import (CameraMotion, CameraView, Codebook, MultiViewObservation,
                              MultiViewRBPF, RotationGrid, TranslationPrior)

GRID = RotationGrid(15.0)
K_CAM = np.array([[200.0, 0.0, 100.0], [0.0, 200.0, 100.0], [0.0, 0.0, 1.0]])
PRIOR = TranslationPrior.from_detections([[0.0, 0.0, 1.0]], [0.005], ("robot",))
#: Brightness of each frame: 0.25 is phi = 0, 0.75 phi = pi, 0.5 orthogonal to the codebook.
EPISODE = (0.25, 0.25, 0.75, 0.5, 0.75, 0.25)
WIDENED_AT, SKIPPED_AT = 2, 3


class _AngleEncoder:
    """Embedding (cos phi, sin phi, 0) with phi = 2 pi (brightness - 1/4); (0, 0, 1) at 1/2."""

    fingerprint = "brightness-angle"
    crop_shape = (16, 16)

    def encode(self, crops):
        v = np.asarray(crops, np.float64).reshape(len(crops), -1).mean(axis=1)
        phi = 2 * np.pi * (v - 0.25)
        out = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(v)], axis=1)
        out[np.abs(v - 0.5) < 0.01] = [0.0, 0.0, 1.0]
        return out.astype(np.float32)


def _codebook() -> Codebook:
    a = GRID.angles()[..., 0]                                 # azimuth of every bin
    return Codebook(np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1), GRID,
                    "azimuth", _AngleEncoder.fingerprint)


CODEBOOK = _codebook()


def _frame(brightness: float) -> MultiViewObservation:
    return MultiViewObservation((CameraView(np.full((200, 200), brightness), K_CAM, np.eye(4),
                                            "robot"),))


def _filter(cls=MultiViewRBPF, **kw):
    return cls(CODEBOOK, _AngleEncoder(), n_particles=10, crop_size_m=0.25,
               histogram_floor=0.0, **kw).reset(PRIOR, rng=0)


class _OldWrapper(MultiViewRBPF):
    """The comparison's retry as it was wrapped around the filter: on an underflow, set
    ``likelihood_sigma`` twice and four times as wide and update again, then skip."""

    def reset(self, prior=None, *, rng=None):
        self.widened = self.skipped = 0
        return super().reset(prior, rng=rng)

    def _update(self, observation):
        sigma = self.likelihood_sigma
        try:
            for factor in (1.0, 2.0, 4.0):
                self.likelihood_sigma = sigma * factor
                try:
                    belief = super()._update(observation)
                except LikelihoodUnderflowError:
                    continue
                self.widened += factor > 1
                return belief
        finally:
            self.likelihood_sigma = sigma
        self.skipped += 1
        return self.belief_


def _run(f):
    out = []
    for v in EPISODE:
        e = f.step(CameraMotion(np.eye(4)), _frame(v))
        out.append((e, f.belief_.histograms.copy(), f.belief_.log_weights.copy()))
    return out


def test_widening_filter_gives_the_old_wrappers_estimates_on_an_underflowing_episode():
    new = _filter()                                           # underflow_widening=(2.0, 4.0)
    old = _filter(_OldWrapper, underflow_widening=None)
    counts = []
    for k, ((a, ha, wa), (b, hb, wb)) in enumerate(zip(_run(new), _run(old))):
        np.testing.assert_array_equal(a.state, b.state)
        np.testing.assert_array_equal(ha, hb)
        np.testing.assert_array_equal(wa, wb)
        counts.append((a.info["widened_updates"], a.info["skipped_updates"]))
    assert (new.n_widened_, new.n_skipped_) == (old.widened, old.skipped) == (1, 1)
    assert counts[WIDENED_AT - 1] == (0, 0) and counts[WIDENED_AT] == (1, 0)
    assert counts[SKIPPED_AT] == (1, 1) and counts[-1] == (1, 1)
    assert new.likelihood_sigma == 0.05                       # no parameter changed


def test_widened_update_is_the_update_at_four_sigma():
    """The retry that succeeds is exactly an update with likelihood_sigma = 4 x 0.05."""
    f, g = _filter(), _filter(underflow_widening=None)
    for v in EPISODE[:WIDENED_AT]:
        f.step(CameraMotion(np.eye(4)), _frame(v))
        g.step(CameraMotion(np.eye(4)), _frame(v))
    f.predict(CameraMotion(np.eye(4)))
    g.predict(CameraMotion(np.eye(4)))
    g.likelihood_sigma = 0.2                                  # the reference: set, not retried
    f.update(_frame(EPISODE[WIDENED_AT]))
    g.update(_frame(EPISODE[WIDENED_AT]))
    np.testing.assert_array_equal(f.belief_.histograms, g.belief_.histograms)
    np.testing.assert_array_equal(f.estimate().state, g.estimate().state)
    assert f.n_widened_ == 1 and g.n_widened_ == 0


def test_without_widening_the_typed_error_is_raised_and_nothing_changes():
    f = _filter(underflow_widening=None)
    for v in EPISODE[:WIDENED_AT]:
        f.step(CameraMotion(np.eye(4)), _frame(v))
    f.predict(CameraMotion(np.eye(4)))
    before, n_updates = f.belief_, f.n_updates_
    with pytest.raises(LikelihoodUnderflowError, match="every particle") as err:
        f.update(_frame(EPISODE[WIDENED_AT]))
    assert isinstance(err.value, ValueError)                  # bad input to the update
    assert f.belief_ is before and f.n_updates_ == n_updates
    assert (f.n_widened_, f.n_skipped_) == (0, 0)


def test_too_little_widening_skips_the_update():
    """Twice the width is not enough here: the update is skipped, the prediction kept."""
    f = _filter(underflow_widening=(2.0,))
    for v in EPISODE[:WIDENED_AT]:
        f.step(CameraMotion(np.eye(4)), _frame(v))
    f.predict(CameraMotion(np.eye(4)))
    predicted = f.belief_
    e = f.update(_frame(EPISODE[WIDENED_AT])).estimate()
    assert f.belief_ is predicted
    assert (e.info["widened_updates"], e.info["skipped_updates"]) == (0, 1)
    f.reset(PRIOR, rng=0)                                     # counts start over
    assert (f.n_widened_, f.n_skipped_) == (0, 0)


@pytest.mark.parametrize("bad", ["24", 2.0, (2.0, 0.0), (np.nan,), (2.0, "wide")])
def test_bad_widening_is_refused_at_reset(bad):
    with pytest.raises(ValueError, match="underflow_widening"):
        _filter(underflow_widening=bad)


def test_comparison_records_the_filters_counts_in_its_state():
    """The comparison's estimator reports the filter's own counts as state entries 8 and 9
    (its metrics ``widened_updates`` and ``skipped_updates``), as its wrapper did."""
    from probrob.experiments.tracking import TrackingRBPF

    f, ref = _filter(TrackingRBPF), _filter(_OldWrapper, underflow_widening=None)
    for v in EPISODE:
        s = f.step(CameraMotion(np.eye(4)), _frame(v)).state
        r = ref.step(CameraMotion(np.eye(4)), _frame(v)).state
        np.testing.assert_array_equal(s[:6], r)
        assert tuple(s[8:10]) == (ref.widened, ref.skipped)   # then the particle mean and covariance
    assert tuple(s[8:10]) == (1, 1)
