"""Sign changes with a dead band, and pan effort from logged pan angles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vision_transport.eval.logs import RunLog
from vision_transport.eval.smoothness import pan_motion, sign_changes


@pytest.mark.parametrize(("x", "band", "expected"), [
    ([1, -1, 1, -1], 0.0, 3),
    ([0.1, 0.02, -0.1], 0.05, 1),      # through the band: one reversal
    ([0.1, -0.04, 0.1], 0.05, 0),      # a dip inside the band is no reversal
    ([0.1, 0.0, 0.0, 0.2], 0.0, 0),    # zeros are no sign
    ([0.1, math.nan, -0.1], 0.0, 1),   # NaN dropped
    ([], 0.1, 0), ([0.3], 0.1, 0),
    ([-0.2, -0.3, 0.06, -0.06, 0.2], 0.05, 3),
])
def test_sign_changes(x, band, expected):
    assert sign_changes(np.array(x, dtype=float), band) == expected


def test_negative_band_is_refused():
    with pytest.raises(ValueError):
        sign_changes(np.zeros(3), -1.0)


def test_pan_motion_integrates_the_pan_rate():
    # One follower; pan goes 0 -> 0.1 -> 0.3 -> 0.2 -> 0.2 over 0.1 s steps: effort
    # 0.1 + 0.2 + 0.1 = 0.4 rad; rates 1, 2, -1, 0 rad/s: one reversal.
    t = np.arange(5) * 0.1
    pan = np.array([[math.nan, 0.0], [math.nan, 0.1], [math.nan, 0.3], [math.nan, 0.2],
                    [math.nan, 0.2]])
    log = RunLog(t, ("leader", "f1"), {"pan_rad": pan})
    out = pan_motion(log, band=0.05)
    assert out["1"]["pan_effort_rad"] == pytest.approx(0.4)
    assert out["1"]["pan_reversals"] == 1
