"""The odometry error model in the belief (``EstimatorNoise.motion``, a drive plant).

``MotionNoise.increment_variance`` is checked against its closed form, and a synthetic
follower whose odometry and the leader's really err as the model says (slip per metre
and radian, a per-run bias of each wheel radius and of the track, drawn per seed) keeps
its belief calibrated through outages with the model, and is over-confident without it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vision_transport.control.geometry import compose, inverse, wrap_angle
from vision_transport.eval.metrics.belief import coverage_90
from vision_transport.perception.estimator import (
    EstimatorNoise,
    LeaderEstimator,
    MotionNoise,
    unicycle_increment,
)
from vision_transport.records import RelativePose

MODEL = MotionNoise(alpha1=1e-3, alpha2=1e-3, alpha3=1e-3, alpha4=1e-4,
                    radius_spread=0.01, track_spread=0.02, track_m=0.287)


def test_increments_sum_to_the_closed_form_of_a_straight_drive():
    d, n = 0.01, 500
    total_d = total_a = 0.0
    for k in range(n):
        var_d, var_a = MODEL.increment_variance(d, 0.0, k * d, 0.0)
        total_d, total_a = total_d + var_d, total_a + var_a
    dist = n * d
    rs2 = MODEL.radius_spread ** 2
    assert total_d == pytest.approx(MODEL.alpha3 * dist + 0.5 * rs2 * dist ** 2)
    assert total_a == pytest.approx(MODEL.alpha2 * dist
                                    + 2.0 * rs2 * dist ** 2 / MODEL.track_m ** 2)


def test_a_turn_in_place_grows_only_the_turn_terms():
    var_d, var_a = MODEL.increment_variance(0.0, 2.0, 0.0, 1.0)
    assert var_d == pytest.approx(MODEL.alpha4 * 2.0)
    assert var_a == pytest.approx(MODEL.alpha1 * 2.0 + MODEL.track_spread ** 2 * (9.0 - 1.0))


def test_no_motion_no_growth():
    assert MODEL.increment_variance(0.0, 0.0, 3.0, 2.0) == (0.0, 0.0)


DT = 0.05
STEPS = 400  # 20 s: two outages of 8 s
MEAS = EstimatorNoise(meas_rel=0.005, meas_theta_rad=0.03, walk_xy=0.0, walk_theta=0.0)


def _true_increment(rng, v, w, bias):
    """A robot's true own-frame increment over DT when its odometry says (v, w): the
    wheels' biases (mean radius, radius difference, track) and slip as the model says."""
    d, a = abs(v) * DT, abs(w) * DT
    e_mean, e_diff, e_track = bias
    sd = math.sqrt(MODEL.alpha3 * d + MODEL.alpha4 * a)
    sa = math.sqrt(MODEL.alpha1 * a + MODEL.alpha2 * d)
    v_true = v * (1.0 + e_mean) + sd * rng.standard_normal() / DT
    w_true = (w * (1.0 + e_track) + v * e_diff / MODEL.track_m
              + sa * rng.standard_normal() / DT)
    return unicycle_increment(v_true, w_true, DT)


def _draw_bias(rng):
    r_left, r_right = 1.0 + MODEL.radius_spread * rng.standard_normal(2)
    return (0.5 * (r_left + r_right) - 1.0, r_right - r_left,
            MODEL.track_spread * rng.standard_normal())


def _coverage_in_outages(motion, seeds=range(40)):
    """Coverage over the steps lost for over 1 s, pooled over ``seeds`` (each seed draws
    its own biases: within a run they are fixed, so its outages are all in or all out)."""
    errs, covs = [], []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        bias_l, bias_f = _draw_bias(rng), _draw_bias(rng)
        truth = np.array([1.5, 0.0, 0.0])
        est = LeaderEstimator(initial_pose=truth.copy(),
                              noise=EstimatorNoise(**{**MEAS.__dict__, "motion": motion}))
        vel = (0.0, 0.0, 0.0, 0.0)
        for k in range(STEPS):
            t = k * DT
            if k:
                v_l, w_l, v_f, w_f = vel
                truth = compose(compose(inverse(_true_increment(rng, v_f, w_f, bias_f)),
                                        truth), _true_increment(rng, v_l, w_l, bias_l))
                truth[2] = wrap_angle(float(truth[2]))
            # seen for 2 s of every 10 s: outages of 8 s
            meas = None
            if (t % 10.0) < 2.0 and k % 2 == 0:
                s = MEAS.meas_rel * math.hypot(truth[0], truth[1])
                z = truth + rng.standard_normal(3) * np.array([s, s, MEAS.meas_theta_rad])
                meas = RelativePose(float(z[0]), float(z[1]), wrap_angle(float(z[2])), 0.0,
                                    0, t, 0.0, 0.0)
            v_l, w_l = 0.5, 0.3 * math.sin(0.1 * t)
            m = est.update(meas, t, v_l, w_l, vel[2], vel[3])
            v_f = v_l + 0.8 * (m[0] - 1.5)
            w_f = 1.5 * math.atan2(m[1], m[0])
            est.hold_velocities(v_l, w_l, v_f, w_f)
            vel = (v_l, w_l, v_f, w_f)
            if est.lost_for_s > 1.0:
                p = est.covariance
                errs.append(m[:2] - truth[:2])
                covs.append((p[0, 0], p[0, 1], p[1, 1]))
    return coverage_90(np.array(errs), np.array(covs))[0]


def test_the_model_keeps_outages_calibrated_and_its_absence_is_over_confident():
    with_model = _coverage_in_outages(MODEL)
    without = _coverage_in_outages(None)
    assert 0.8 <= with_model <= 0.97, with_model
    assert without < 0.5, without
