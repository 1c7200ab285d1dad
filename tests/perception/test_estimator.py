"""LeaderEstimator: exact relative prediction for constant velocities, fusion, bearing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vision_transport.control.geometry import compose, inverse
from vision_transport.perception.estimator import LeaderEstimator
from vision_transport.records import RelativePose


def _world_pose(p0, v, w, t):
    """Closed-form unicycle pose after t with constant (v, w) from p0 in G."""
    x, y, th = p0
    if abs(w) < 1e-12:
        return np.array([x + v * t * math.cos(th), y + v * t * math.sin(th), th])
    return np.array([x + v / w * (math.sin(th + w * t) - math.sin(th)),
                     y - v / w * (math.cos(th + w * t) - math.cos(th)), th + w * t])


@pytest.mark.parametrize("vl,wl,vf,wf", [(0.5, 0.0, 0.4, 0.0), (0.5, 0.3, 0.6, -0.2),
                                         (0.0, 0.4, 0.3, 0.4), (0.8, -0.5, 0.0, 0.0)])
def test_prediction_matches_exact_relative_motion(vl, wl, vf, wf):
    leader0, follower0 = np.array([1.0, 2.0, 0.3]), np.array([-0.5, 1.0, -0.2])
    rel0 = compose(inverse(follower0), leader0)
    meas = RelativePose(*rel0, 0.0, 0, 0.0, 0.0, 0.0)
    est = LeaderEstimator()
    est.update(meas, 0.0, vl, wl, vf, wf)
    for k in range(1, 81):
        t = 0.05 * k
        m = est.update(None, t, vl, wl, vf, wf)
        truth = compose(inverse(_world_pose(follower0, vf, wf, t)), _world_pose(leader0, vl, wl, t))
        assert m[:2] == pytest.approx(truth[:2], abs=1e-9)
        assert math.remainder(m[2] - truth[2], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert est.lost_for_s == pytest.approx(4.0)
    assert est.lost_updates == 80


def test_fusion_gains_and_bearing():
    est = LeaderEstimator(gain_xy=1.0, gain_theta=0.5)
    assert est.pose() is None and est.bearing_in_camera(0.0, 0.05) is None
    assert est.lost_for_s == math.inf
    est.update(RelativePose(2.0, 0.0, 0.0, 0.0, 0, 0.0, 0.0, 0.0), 0.0, 0, 0, 0, 0)
    est.update(RelativePose(2.1, 0.1, 0.2, 0.0, 0, 0.1, 0.0, 0.0), 0.1, 0, 0, 0, 0)
    assert est.pose() == pytest.approx([2.1, 0.1, 0.1])
    assert est.lost_for_s == 0.0
    # a heading jump beyond the gate (the other IPPE branch) does not move the heading
    est.update(RelativePose(2.1, 0.1, 1.0, 0.0, 0, 0.2, 0.0, 0.0), 0.2, 0, 0, 0, 0)
    assert est.pose()[2] == pytest.approx(0.1)
    b = est.bearing_in_camera(pan_rad=0.1, mount_x_m=0.05)
    assert b == pytest.approx(math.atan2(0.1, 2.1 - 0.05) - 0.1)


def test_prior_is_replaced_by_first_measurement():
    est = LeaderEstimator(initial_pose=np.array([1.0, 0.0, 0.0]))
    assert est.pose() == pytest.approx([1.0, 0.0, 0.0]) and not est.measured
    est.update(RelativePose(1.5, 0.2, 0.3, 0.0, 0, 0.0, 0.0, 0.0), 0.0, 0, 0, 0, 0)
    assert est.pose() == pytest.approx([1.5, 0.2, 0.3])
    with pytest.raises(ValueError):
        est.update(None, -1.0, 0, 0, 0, 0)


def test_compose_jacobians_match_finite_differences():
    from vision_transport.control.geometry import compose
    from vision_transport.perception.estimator import _compose_jacobians

    a, b = np.array([0.3, -1.2, 0.7]), np.array([1.1, 0.4, -0.3])
    ja, jb = _compose_jacobians(a, b)
    h = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        np.testing.assert_allclose((compose(a + e, b) - compose(a - e, b)) / (2 * h),
                                   ja[:, k], atol=1e-7)
        np.testing.assert_allclose((compose(a, b + e) - compose(a, b - e)) / (2 * h),
                                   jb[:, k], atol=1e-7)


def test_covariance_grows_while_lost_and_shrinks_on_a_detection():
    """Lost, the position uncertainty grows (faster while the leader drives: its heading
    uncertainty turns into position uncertainty); a detection brings it back to the PnP
    noise at that range."""
    from vision_transport.perception.estimator import EstimatorNoise

    noise = EstimatorNoise()
    est = LeaderEstimator(noise=noise)
    z = RelativePose(1.5, 0.5, 0.0, 0.0, 0, 0.0, 0.0, 0.0)
    est.update(z, 0.0, 0.5, 0.0, 0.5, 0.0)
    s0 = est.position_sigma_m
    assert s0 == pytest.approx(noise.meas_rel * math.hypot(1.5, 0.5))
    sigmas = []
    for k in range(1, 41):
        est.update(None, 0.05 * k, 0.5, 0.0, 0.5, 0.0)
        sigmas.append(est.position_sigma_m)
    assert np.all(np.diff(sigmas) > 0) and sigmas[-1] > 3 * s0
    parked = LeaderEstimator(noise=noise)
    parked.update(z, 0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(1, 41):
        parked.update(None, 0.05 * k, 0.0, 0.0, 0.0, 0.0)
    assert parked.position_sigma_m < sigmas[-1]
    est.update(z, 2.05, 0.5, 0.0, 0.5, 0.0)
    assert est.position_sigma_m == pytest.approx(s0, rel=1e-6)


def test_a_late_measurement_is_carried_to_now_through_the_velocities_since():
    """Both robots change velocities at 1.0 s; a measurement of the true relative pose
    at its exposure (0.9 s) arrives 0.3 s later: fused whole (gains 1), the belief is the
    true pose of now, though the prior belief had drifted."""
    leader0, follower0 = np.array([1.5, 0.4, 0.2]), np.array([0.0, 0.0, 0.0])
    phases = [(0.0, (0.5, 0.2, 0.4, -0.1)), (1.0, (0.3, -0.4, 0.6, 0.3))]

    def world(t):
        lead, fol = leader0, follower0
        for k, (start, (vl, wl, vf, wf)) in enumerate(phases):
            end = phases[k + 1][0] if k + 1 < len(phases) else math.inf
            dt = min(t, end) - start
            if dt <= 0:
                break
            lead, fol = _world_pose(lead, vl, wl, dt), _world_pose(fol, vf, wf, dt)
        return compose(inverse(fol), lead)

    est = LeaderEstimator(initial_pose=world(0.0) + [0.3, -0.2, 0.1], gain_theta=1.0)
    first = RelativePose(*world(0.0), 0.0, 0, 0.0, 0.0, 0.0)
    est.update(first, 0.0, *phases[0][1])
    est.update(None, 0.05, *phases[0][1])
    est._m = est._m + np.array([0.2, 0.1, 0.05])  # the belief drifts
    late = RelativePose(*world(0.9), 0.0, 0, 0.9, 0.0, 0.0)
    for k in range(2, 25):
        t = 0.05 * k
        vel = phases[1][1] if t >= 1.0 - 1e-9 else phases[0][1]
        m = est.update(late if abs(t - 1.2) < 1e-9 else None, t, *vel, late=True)
        if abs(t - 1.2) < 1e-9:
            assert m[:2] == pytest.approx(world(1.2)[:2], abs=1e-9)
            assert math.remainder(m[2] - world(1.2)[2], 2 * math.pi) == pytest.approx(
                0.0, abs=1e-9)

    # it counts as lost since its exposure, and its noise grew over its age
    assert est.lost_for_s == pytest.approx(0.3)


def test_position_sigma_is_the_largest_eigenvalue_of_the_position_block():
    """The closed form against LAPACK on random covariances (round, elongated, nearly
    singular)."""
    rng = np.random.default_rng(11)
    est = LeaderEstimator(initial_pose=np.array([1.0, 0.0, 0.0]))
    for k in range(200):
        A = rng.normal(size=(3, 3)) * 10.0 ** rng.uniform(-4, 0, 3)
        P = A @ A.T + (0.0 if k % 3 else 1e-12) * np.eye(3)
        est._P = P
        expected = math.sqrt(max(np.linalg.eigvalsh(P[:2, :2])[-1], 0.0))
        assert est.position_sigma_m == pytest.approx(expected, rel=1e-9, abs=1e-15)
