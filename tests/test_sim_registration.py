"""Registration (Arun / Kabsch-Umeyama), FRE/TRE, Fitzpatrick's prediction, the tracker model."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from snakeik.sim.registration import RigidTransform, fit_rigid, fre, predicted_fre_rms, predicted_tre_rms, tre
from snakeik.sim.tracker import TrackerModel, default_fiducials, random_tracker_pose

FID = default_fiducials()
#: Fig. 10 targets (default posture tip and Table 2 rows 13-15), mm.
TARGETS = np.array(
    [[128.24, 0, 0], [124.266, -26.778, -10.907], [52.552, -106.386, 11.648], [29.67, 104.466, 19.317]]
)


@pytest.mark.parametrize("seed", range(20))
def test_zero_noise_registration_is_exact(seed):
    rng = np.random.default_rng(seed)
    truth = random_tracker_pose(rng)  # robot -> tracker, 1.5 m away
    est = fit_rigid(truth.apply(FID), FID)  # tracker -> robot
    inv = truth.inverse()
    assert np.abs(est.rotation - inv.rotation).max() < 1e-12
    scale = np.abs(truth.apply(FID)).max()  # coordinates up to ~1.6e3 mm
    assert np.abs(est.translation - inv.translation).max() < 1e-12 * scale
    assert np.linalg.det(est.rotation) == pytest.approx(1.0, abs=1e-12)
    assert fre(est, truth.apply(FID), FID) < 1e-12 * scale
    assert tre(est, inv, truth.apply(TARGETS)).max() < 1e-12 * scale


def test_never_returns_a_reflection():
    # a mirrored point set: the best proper rotation, det +1 (Umeyama's correction)
    a = np.random.default_rng(0).normal(size=(8, 3)) * 50
    b = a * [1, 1, -1]
    fit = fit_rigid(a, b)
    assert np.linalg.det(fit.rotation) == pytest.approx(1.0)


def test_mean_tre_over_1000_noisy_trials_is_fitzpatricks_prediction():
    trk = TrackerModel()  # 0.25 mm RMS
    rng = np.random.default_rng(7)
    n = 1000
    truth = [random_tracker_pose(rng) for _ in range(n)]
    tr = RigidTransform(np.stack([t.rotation for t in truth]), np.stack([t.translation for t in truth]))
    meas = trk.measure(tr.apply(np.broadcast_to(FID, (n, *FID.shape))), rng)
    est = fit_rigid(meas, np.broadcast_to(FID, meas.shape))
    t = tre(est, tr.inverse(), tr.apply(np.broadcast_to(TARGETS, (n, *TARGETS.shape))))  # (n, 4)
    predicted = predicted_tre_rms(FID, TARGETS, trk.noise_rms_mm)
    # Fitzpatrick's formula is for the RMS TRE; for a near-isotropic 3-D Gaussian error the mean
    # magnitude is sqrt(8 / (3 pi)) of the RMS (Maxwell distribution).  Both within 10 %.
    rms = np.sqrt((t**2).mean(axis=0))
    assert np.all(np.abs(rms / predicted - 1) < 0.10), rms / predicted
    mean = t.mean(axis=0)
    assert np.all(np.abs(mean / (predicted * math.sqrt(8 / (3 * math.pi))) - 1) < 0.10)
    f = fre(est, meas, np.broadcast_to(FID, meas.shape))
    assert abs(math.sqrt((f**2).mean()) / predicted_fre_rms(0.25, FID.shape[0]) - 1) < 0.05


@given(seed=st.integers(0, 2**31 - 1), shape=st.sampled_from([(), (1,), (3,), (2, 2)]))
def test_batch_fit_equals_loop(seed, shape):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(*shape, 5, 3)) * 40
    b = a + rng.normal(size=a.shape)
    batch = fit_rigid(a, b)
    flat_a, flat_b = a.reshape(-1, 5, 3), b.reshape(-1, 5, 3)
    rots = batch.rotation.reshape(-1, 3, 3)
    for i in range(flat_a.shape[0]):
        one = fit_rigid(flat_a[i], flat_b[i])
        assert np.allclose(one.rotation, rots[i], atol=1e-12)


def test_inverse_and_matrix_round_trip():
    t = random_tracker_pose(np.random.default_rng(3))
    p = np.random.default_rng(4).normal(size=(5, 3))
    assert np.allclose(t.inverse().apply(t.apply(p)), p, atol=1e-10)
    m = t.matrix()
    assert np.allclose(m[:3, :3] @ p.T + m[:3, 3:4], t.apply(p).T)


@pytest.mark.parametrize(
    ("a", "b", "match"),
    [
        (np.zeros((2, 3)), np.zeros((2, 3)), "at least 3"),
        (np.zeros((4, 2)), np.zeros((4, 2)), "source"),
        (np.zeros((4, 3)), np.zeros((5, 3)), "target"),
        (np.full((4, 3), np.nan), np.zeros((4, 3)), "source"),
    ],
)
def test_bad_point_sets_are_named(a, b, match):
    with pytest.raises(ValueError, match=match):
        fit_rigid(a, b)


def test_tracker_noise_has_the_stated_rms_and_zero_noise_is_exact():
    rng = np.random.default_rng(5)
    p = np.zeros((200_000, 3))
    e = TrackerModel().measure(p, rng)
    assert math.sqrt((e**2).sum(axis=1).mean()) == pytest.approx(0.25, rel=0.01)
    assert TrackerModel(frames=4).measurement_rms_mm == pytest.approx(0.125)
    assert TrackerModel().measurement_s == pytest.approx(1 / 60)
    assert np.array_equal(TrackerModel(noise_rms_mm=0.0).measure(p[:3] + 1.0, rng), p[:3] + 1.0)
    with pytest.raises(ValueError, match="rate_hz"):
        TrackerModel(rate_hz=0.0)
    with pytest.raises(ValueError, match="frames"):
        TrackerModel(frames=0)


@given(seed=st.integers(0, 2**31 - 1), m=st.integers(3, 12), spread=st.floats(1.0, 500.0))
def test_fit_recovers_any_rigid_transform_of_a_generic_point_set(seed, m, spread):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(m, 3)) * spread
    # a generic (non-collinear) configuration: its second singular value is not tiny
    s = np.linalg.svd(a - a.mean(axis=0), compute_uv=False)
    if s[1] < 1e-3 * s[0]:
        return
    truth = random_tracker_pose(rng, distance_mm=float(rng.uniform(0, 2000)))
    est = fit_rigid(a, truth.apply(a))
    scale = max(1.0, float(np.abs(truth.apply(a)).max()))
    cond = s[0] / s[1]
    assert np.abs(est.rotation - truth.rotation).max() < 1e-12 * cond
    assert np.abs(est.apply(a) - truth.apply(a)).max() < 1e-12 * scale * cond
