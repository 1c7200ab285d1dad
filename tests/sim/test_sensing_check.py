"""A short sensing-check: files and JSON keys."""

from __future__ import annotations

import json

from vision_transport.eval.sensing import run_sensing_check


def test_short_sensing_check(tmp_path):
    rep = run_sensing_check(tmp_path, n_poses=6, seed=1, width_px=320, height_px=240,
                            n_false_positive_frames=4)
    for name in ("sensing.csv", "sensing.json", "camera.yaml", "frames/pose_0000.png",
                 "frames/pose_0005.png"):
        assert (tmp_path / name).is_file(), name
    m = json.loads((tmp_path / "sensing.json").read_text())
    for key in ("detection_rate", "detection_rate_near", "position_rms_m", "position_rel_rms",
                "heading_rms_deg", "false_positives", "render_ms", "detect_ms", "pnp_ms",
                "lidar_max_error_m", "refinement_comparison", "targets"):
        assert key in m, key
    assert m["lidar_max_error_m"] <= 1e-3
    assert m["false_positives"] == 0
    lines = (tmp_path / "sensing.csv").read_text().splitlines()
    assert len(lines) == 7 and lines[0].startswith("pose,range_m")
    assert len(rep.summary_lines()) >= 6
    assert not list(tmp_path.rglob("*.tmp"))
