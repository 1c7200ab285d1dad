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


def test_compare_on_generated_layouts_pairs_the_runs(tmp_path, capsys):
    out = tmp_path / "layouts"
    args = ["bench", "loop", "paper-experiment", "--compare", "--layouts", "1", "--families",
            "mixed,wall", "--out", str(out), "--duration", "1", "--set",
            "camera.width_px=320", "--set", "camera.height_px=240"]
    assert main(args) == 0
    rows = json.loads((out / "compare.json").read_text())
    assert [(r["family"], r["layout"]) for r in rows] == [("mixed", 0), ("wall", 0)]
    for r in rows:
        assert 0.0 <= r["pose_diff_m"] < 0.5  # 1 s apart at most a little
        assert r["success_full"] is False and r["goal_s_full"] is None
    assert (out / "wall" / "layout000" / "window" / "summary.json").is_file()
    assert "2 of 2 pairs agree on success" in capsys.readouterr().out


def test_largest_pose_difference_of_a_run_with_itself_is_zero(tmp_path):
    from vision_transport.studies.compare import largest_pose_difference

    run = tmp_path / "run"
    assert main(["run", "paper-experiment", "--duration", "0.3", "--no-plots", "--set",
                 "sensing.mode=ideal", "--out", str(run)]) == 0
    assert largest_pose_difference(run, run) == 0.0


def test_compare_names_a_bad_family(capsys):
    assert main(["bench", "loop", "--compare", "--layouts", "1", "--families", "hedge"]) == 2
    assert "families" in capsys.readouterr().err
