"""Window and full render modes in the closed loop: same detections, safe fallbacks."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vision_transport.config import load_scenario
from vision_transport.onboard import follower as follower_module
from vision_transport.sim.simulation import Simulation
from vision_transport.studies.run import run_scenario

QUIET = ["camera.width_px=320", "camera.height_px=240", "camera.pixel_noise_std=0",
         "lidar.noise_std_m=0", "scenario.duration_s=1.5"]


def _frames(mode: str, extra: list[str] = ()) -> list:
    sc = load_scenario("paper-experiment", [*QUIET, f"camera.render_mode={mode}", *extra])
    out = []
    with Simulation(sc) as sim:
        while not sim.done:
            out += [fs for fs in sim.step().followers if fs.frame is not None]
    return out


def test_a_short_closed_loop_sees_the_same_in_both_modes():
    full, window = _frames("full"), _frames("window")
    assert len(full) == len(window) == 2 * 16
    assert all(fs.window_px is None for fs in full)
    assert sum(fs.window_px is not None for fs in window) >= len(window) - 2
    for a, b in zip(full, window, strict=True):
        assert (a.number, a.frame.index) == (b.number, b.frame.index)
        assert (a.measurement is None) == (b.measurement is None)
        if a.measurement is not None:
            np.testing.assert_allclose(a.measurement.as_array(), b.measurement.as_array(),
                                       atol=1e-9)
        assert a.v_mps == pytest.approx(b.v_mps, abs=1e-9)
    # the windows are a small part of the image
    areas = [b.window_px[2] * b.window_px[3] for b in window if b.window_px is not None]
    assert np.median(areas) < 0.25 * 320 * 240


def test_a_window_that_misses_falls_back_to_the_same_exposure_in_full(monkeypatch):
    monkeypatch.setattr(follower_module.FollowerAgent, "window_request",
                        lambda self, t_s: (0, 0, 64, 48))  # the sky corner: no tag there
    frames = _frames("window")
    assert all(fs.window_px == (0, 0, 64, 48) for fs in frames)
    assert all(fs.fallback and fs.frame.window_px is None for fs in frames)
    assert all(fs.measurement is not None for fs in frames)
    assert [fs.frame.index for fs in frames if fs.number == 1] == list(range(16))


def test_after_lost_frames_the_camera_asks_for_full_frames():
    sc = load_scenario("paper-experiment", QUIET)
    with Simulation(sc) as sim:
        sim.step()
        agent = sim._followers[0]
        assert agent.window_request(0.05) is not None
        agent.lost_frames = sc.camera.window_lost_frames
        assert agent.window_request(0.05) is None


def test_saved_frames_are_full_and_saving_changes_no_result(tmp_path):
    sc = load_scenario("paper-experiment", ["camera.width_px=320", "camera.height_px=240",
                                            "scenario.duration_s=0.5"])
    _, a = run_scenario(sc, tmp_path / "a", frames_every=2, plots=False, record_timing=False)
    _, b = run_scenario(sc, tmp_path / "b", plots=False, record_timing=False)
    for name in ("log.csv", "camera.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    saved = sorted((a / "frames").glob("*.png"))
    assert [p.name for p in saved] == ["f1_000000.png", "f1_000002.png", "f1_000004.png",
                                       "f2_000000.png", "f2_000002.png", "f2_000004.png"]
    assert all(cv2.imread(str(p)).shape == (240, 320, 3) for p in saved)
    rows = [r.split(",") for r in (a / "camera.csv").read_text().splitlines()]
    window_col = rows[0].index("window_px")
    assert all(int(r[window_col]) > 0 for r in rows[1:])  # every frame tried a window
