"""Known answers of the slot-to-tag view checks (:mod:`vision_transport.control.sightlines`)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vision_transport.control.formation import formation_slots
from vision_transport.control.sightlines import sightline_clearances, tag_view_angles


def test_view_angle_of_a_slot_straight_behind_and_one_at_45_degrees():
    slots = formation_slots([(1.0, 0.0), (1.0, 1.0)])
    angles = tag_view_angles(slots, tag_x=0.0, mount_x=0.0)
    assert angles == pytest.approx([0.0, math.pi / 4])


def test_view_angle_counts_the_tag_offset_and_the_camera_mount():
    # Camera at -1 + 0.1, tag at -0.2: 0.7 m behind the tag, 0.7 m aside: 45 deg.
    angles = tag_view_angles(formation_slots([(1.0, 0.7)]), tag_x=-0.2, mount_x=0.1)
    assert angles == pytest.approx([math.pi / 4])


def test_a_slot_behind_another_on_the_line_to_the_tag_is_blocked_by_its_body():
    slots = formation_slots([(1.0, 1.0), (2.0, 2.0)])
    gaps = sightline_clearances(slots, [0.2, 0.2], tag_x=0.0, mount_x=0.0)
    # Follower 2's line runs through follower 1's centre; follower 1's line passes
    # follower 2 nowhere nearer than its own camera end: |(-2,2) - (-1,1)| - 0.2.
    assert gaps[1] == pytest.approx(-0.2)
    assert gaps[0] == pytest.approx(math.sqrt(2.0) - 0.2)


def test_a_single_follower_has_nothing_in_its_way():
    assert np.isinf(sightline_clearances(formation_slots([(1.0, 0.5)]), [0.2], -0.2, 0.1))[0]


@given(st.floats(0.5, 4.0), st.floats(-3.0, 3.0), st.floats(0.05, 0.5))
def test_gap_is_the_distance_to_the_segment_less_the_radius(s, q, r):
    # A second follower at the segment's midpoint is always on it.
    slots = formation_slots([(s, q), (s / 2.0, q / 2.0)])
    gaps = sightline_clearances(slots, [r, r], tag_x=0.0, mount_x=0.0)
    assert gaps[0] == pytest.approx(-r, abs=1e-9)
