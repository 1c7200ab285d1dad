"""The camera-tracking laws (control/camera_pan.py): the paper's and the feedforward."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vision_transport.control.camera_pan import (
    bearing_rate,
    pan_rate,
    pan_rate_feedforward,
)
from vision_transport.control.geometry import compose, inverse, unicycle_integrate


def _bearing(leader_G, follower_G, mount_x, target_x):
    rel = compose(inverse(follower_G), leader_G)
    px = rel[0] + target_x * math.cos(rel[2])
    py = rel[1] + target_x * math.sin(rel[2])
    return math.atan2(py, px - mount_x)


finite = st.floats(-1.0, 1.0)


@given(x=st.floats(0.8, 3.0), y=st.floats(-1.5, 1.5), th=st.floats(-1.0, 1.0),
       v_l=finite, w_l=finite, v_f=finite, w_f=finite)
@settings(max_examples=60, deadline=None)
def test_bearing_rate_matches_finite_differences(x, y, th, v_l, w_l, v_f, w_f):
    """Both robots move as unicycles for +-h; the central difference of the bearing of
    the leader's back tag point (0.25 m behind its centre) from the pan axis."""
    mount_x, target_x, h = 0.05, -0.25, 1e-5
    follower = np.zeros(3)
    leader = np.array([x, y, th])

    def at(dt):
        lg = np.array(unicycle_integrate(*leader, v_l, w_l, dt))
        fg = np.array(unicycle_integrate(*follower, v_f, w_f, dt))
        return _bearing(lg, fg, mount_x, target_x)

    fd = (at(h) - at(-h)) / (2 * h)
    got = bearing_rate(leader, mount_x, target_x, v_l, w_l, v_f, w_f)
    assert got == pytest.approx(fd, abs=1e-5)


def test_bearing_rate_known_answers():
    # Both driving straight ahead at the same speed, the leader ahead: the bearing stays.
    assert bearing_rate((2.0, 0.5, 0.0), 0.0, 0.0, 0.5, 0.0, 0.5, 0.0) == pytest.approx(0.0)
    # The follower turning on the spot at 0.3 rad/s: the bearing turns at -0.3 rad/s.
    assert bearing_rate((2.0, 0.5, 0.0), 0.0, 0.0, 0.0, 0.0, 0.0, 0.3) == pytest.approx(-0.3)
    # A leader 2 m ahead crossing to the left at 0.4 m/s: 0.2 rad/s.
    assert bearing_rate((2.0, 0.0, math.pi / 2), 0.0, 0.0, 0.4, 0.0, 0.0, 0.0) == \
        pytest.approx(0.2)


@given(delta=st.floats(-1.5, 1.5), br=st.floats(-5.0, 5.0))
@settings(max_examples=100, deadline=None)
def test_feedforward_is_the_paper_law_plus_the_bearing_rate_saturated(delta, br):
    rate = pan_rate_feedforward(delta, 0.4, 1.0, 3.0, br)
    assert -3.0 <= rate <= 3.0
    assert rate == pytest.approx(max(-3.0, min(3.0, br + pan_rate(delta, 0.4, 1.0, 1e9))))
    assert pan_rate_feedforward(delta, 0.4, 1.0, 3.0, 0.0) == pytest.approx(
        pan_rate(delta, 0.4, 1.0, 3.0))
