"""Shares that arrive late (latency, lost messages) are carried forward and filtered
more widely; a share one control period old is taken as it is (the zero-latency
exchange, unchanged)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vision_transport.onboard.messages import (
    SHARE_MARGIN_MAX_M,
    PoseShare,
    share_margin,
    share_position,
)

DT = 0.05


def test_a_share_one_period_old_is_taken_as_it_is():
    share = PoseShare(2, 1.0, 3.0, 4.0, 0.5, 1.0, 0.2)
    np.testing.assert_array_equal(share_position(share, 1.0 + DT, DT), [3.0, 4.0])
    assert share_margin(share, 1.0 + DT, DT) == 0.0


def test_a_late_share_is_carried_forward_along_its_heading():
    share = PoseShare(2, 1.0, 0.0, 0.0, math.pi / 2, 1.0, 0.0)
    # 0.45 s old: 0.4 s beyond the period, 1 m/s north.
    np.testing.assert_allclose(share_position(share, 1.45, DT), [0.0, 0.4], atol=1e-12)
    assert share_margin(share, 1.45, DT) == pytest.approx(0.2)
    assert share_margin(share, 5.0, DT) == SHARE_MARGIN_MAX_M
    # Turning: the exact unicycle arc.
    arc = PoseShare(2, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0)
    x, y = share_position(arc, math.pi / 2 + DT, DT)
    assert (x, y) == pytest.approx((1.0, 1.0))


def test_a_share_without_heading_is_not_extrapolated():
    share = PoseShare(1, 0.0, 1.0, 2.0)
    np.testing.assert_array_equal(share_position(share, 3.0, DT), [1.0, 2.0])
