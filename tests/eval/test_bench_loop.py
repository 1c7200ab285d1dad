"""bench loop: both render modes over the same simulated time, per-stage figures."""

from __future__ import annotations

import json

from vision_transport.cli import main


def test_bench_loop_reports_both_modes(capsys):
    args = ["bench", "loop", "paper-experiment", "--duration", "0.5", "--json",
            "--set", "camera.width_px=320", "--set", "camera.height_px=240"]
    assert main(args) == 0
    r = json.loads(capsys.readouterr().out)
    full, win = r["modes"]["full"], r["modes"]["window"]
    assert full["steps"] == win["steps"] == 11 and full["frames"] == win["frames"] == 12
    assert full["window_frames"] == 0 and win["window_frames"] == 12
    assert win["median_window_px"] < 0.25 * 320 * 240
    assert full["culled_frames"] == win["culled_frames"] == 0  # every window found the tag
    assert full["mean_rendered_px"] == 320 * 240 > win["mean_rendered_px"]
    for mode in (full, win):
        assert set(mode["ms_per_frame"]) == {"render", "noise", "detect", "pnp", "perception"}
        assert set(mode["ms_per_step"]) == {"lidar", "controller", "logging", "other"}
        assert all(v >= 0.0 for v in mode["ms_per_frame"].values())
        assert mode["real_time_factor"] > 0.0
    assert full["tag_loss_rate"] == win["tag_loss_rate"] == 0.0
    assert set(r["ratio"]) == {"perception_per_frame", "real_time_factor"}
