"""bench loop --compare: whole runs per seed in both render modes, through the batch."""

from __future__ import annotations

import json

from vision_transport.cli import main


def test_compare_runs_both_modes_and_resumes(tmp_path, capsys):
    out = tmp_path / "cmp"
    args = ["bench", "loop", "paper-experiment", "--compare", "--seeds", "0", "--out", str(out),
            "--duration", "0.6", "--set", "camera.width_px=320", "--set",
            "camera.height_px=240"]
    assert main(args) == 0
    rows = json.loads((out / "compare.json").read_text())
    assert [(r["seed"], r["follower"]) for r in rows] == [(0, 1), (0, 2)]
    for r in rows:
        assert abs(r["loss_diff_pp"]) <= 100.0 and r["goal_full"] == r["goal_window"]
    assert (out / "full" / "seed0" / "summary.json").is_file()
    assert (out / "window" / "seed0" / "summary.json").is_file()
    stamp = (out / "full" / "seed0" / "summary.json").stat().st_mtime_ns
    capsys.readouterr()
    assert main(args) == 0  # resumed: the finished runs are read back, not run again
    assert (out / "full" / "seed0" / "summary.json").stat().st_mtime_ns == stamp
    assert "largest |tag-loss difference|" in capsys.readouterr().out
