"""``--objective`` of sweep and tune: the per-run figures on made-up summaries (known
answers), the best point by each, the option reaching a study, and a resume with another
objective recomputing from the stored runs."""

from __future__ import annotations

import json
import math

import pytest

from vision_transport.cli import main
from vision_transport.errors import ConfigError
from vision_transport.studies.objectives import (
    DEFAULT_OBJECTIVE,
    OBJECTIVES,
    get_objective,
    worst_belief_error,
    worst_tag_loss,
    worst_true_tracking_error,
)
from vision_transport.studies.sweep import best_point, run_sweep


def _summary(*followers):
    """A summary.json with these followers: (tag loss, true tracking RMS, belief RMS)."""
    return {"followers": {str(i + 1): {"tag_loss_rate": a, "true_tracking_error_rms_m": b,
                                       "belief_error_rms_m": c}
                          for i, (a, b, c) in enumerate(followers)}}


def test_each_objective_is_the_worst_follower_of_its_own_key():
    s = _summary((0.10, 0.05, 0.02), (0.30, 0.04, 0.07))
    assert worst_tag_loss(s) == 0.30
    assert worst_true_tracking_error(s) == 0.05   # follower 1, not the one losing more
    assert worst_belief_error(s) == 0.07
    assert [OBJECTIVES[n].per_run(s) for n in ("tag-loss", "tracking", "belief")] == \
        [0.30, 0.05, 0.07]


def test_a_follower_without_a_value_leaves_the_run_without_one():
    s = _summary((0.1, None, 0.02), (0.2, 0.04, math.nan))
    assert math.isnan(worst_true_tracking_error(s)) and math.isnan(worst_belief_error(s))
    assert worst_tag_loss(s) == 0.2
    assert math.isnan(worst_tag_loss({"followers": {}}))


def test_a_summary_from_before_the_belief_key_is_not_stored_for_belief():
    s = _summary((0.1, 0.05, 0.02))
    del s["followers"]["1"]["belief_error_rms_m"]
    assert OBJECTIVES["tracking"].stored_in(s)
    assert not OBJECTIVES["belief"].stored_in(s)


def test_names_units_and_the_default():
    assert DEFAULT_OBJECTIVE == "tracking"
    assert OBJECTIVES["tag-loss"].shown(0.125) == "12.5%"
    assert OBJECTIVES["tracking"].shown(0.0456) == "0.046 m"
    assert OBJECTIVES["belief"].axis == "worst-follower belief-error RMS (m)"
    assert OBJECTIVES["belief"].shown(None) == "-"
    with pytest.raises(ConfigError, match="tag-loss, tracking, belief"):
        get_objective("loss")


def _point(name, loss, track, effort=1.0, ok=True):
    return {"point": name, "feasible": ok, "pan_effort_rad_mean": effort,
            "worst_follower_tag_loss_rate_mean": loss,
            "worst_follower_tracking_error_rms_m_mean": track,
            "worst_follower_belief_error_rms_m_mean": math.nan}


def test_the_best_point_depends_on_the_objective():
    points = [_point("a", 0.05, 0.30), _point("b", 0.20, 0.08), _point("c", 0.01, 0.01, ok=False),
              _point("d", 0.20, 0.08, effort=0.5)]
    assert best_point(points, OBJECTIVES["tag-loss"])["point"] == "a"
    # Tracking: b and d tie, the lower pan effort wins; c is infeasible.
    assert best_point(points, OBJECTIVES["tracking"])["point"] == "d"
    assert best_point(points, OBJECTIVES["belief"]) is None   # no point has it


TINY = ["--duration", "0.4", "--set", "plant.model=ideal", "--set", "camera.width_px=160",
        "--set", "camera.height_px=120", "--no-progress"]


def _sweep(capsys, out, *extra):
    code = main(["sweep", "paper-experiment", "--delta-c", "0.1,0.4", "--k-c", "1",
                 "--out", str(out), *TINY, *extra])
    captured = capsys.readouterr()
    assert code == 0
    return captured.out, captured.err, json.loads((out / "sweep.json").read_text())


def test_the_option_reaches_the_study_and_a_resume_recomputes(tmp_path, capsys):
    out, err, data = _sweep(capsys, tmp_path / "s", "--objective", "belief")
    assert data["objective"]["name"] == "belief" and data["objective"]["unit"] == "m"
    assert data["plant"] == "ideal" and data["warnings"] == [] and err == ""
    assert 'objective = "belief"' in (tmp_path / "s" / "study.toml").read_text()
    assert "objective: belief, worst-follower belief-error RMS (m)" in out
    assert "worst f belief m" in out and "worst f loss" in out   # tag loss beside it
    for p in data["points"]:
        runs = [r for r in data["runs"] if r["point"] == p["point"]]
        assert p["worst_follower_belief_error_rms_m_mean"] == pytest.approx(
            runs[0]["worst_follower_belief_error_rms_m"])
    for name in ("worst_follower_belief_error", "worst_follower_tracking_error",
                 "worst_follower_tag_loss", "pan_effort"):
        assert (tmp_path / "s" / "heatmaps" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"

    # Another objective: nothing is run again, the figures are the same runs', the
    # change is said once on stderr and recorded.
    out2, err2, again = _sweep(capsys, tmp_path / "s", "--objective", "tag-loss")
    assert "2 of 2 runs read back" in out2
    assert again["objective"]["name"] == "tag-loss" and again["runs"] == [
        {**r, "wall_time_s": again["runs"][k]["wall_time_s"]}
        for k, r in enumerate(data["runs"])]
    assert err2.count("warning") == 1 and "objective 'belief' -> 'tag-loss'" in err2


def test_a_run_without_the_objectives_key_is_run_again(tmp_path, capsys):
    _sweep(capsys, tmp_path / "s")
    path = tmp_path / "s" / "runs" / "dc0.1_kc1" / "seed0" / "summary.json"
    summary = json.loads(path.read_text())
    for f in summary["followers"].values():
        del f["belief_error_rms_m"]   # as a run made before belief.csv existed
    path.write_text(json.dumps(summary))
    out, _, _ = _sweep(capsys, tmp_path / "s")                    # tracking: both resume
    assert "2 of 2 runs read back" in out
    out, _, data = _sweep(capsys, tmp_path / "s", "--objective", "belief")
    assert "1 of 2 runs read back" in out
    assert all(math.isfinite(r["worst_follower_belief_error_rms_m"]) for r in data["runs"])


@pytest.mark.parametrize("command", [["sweep", "--delta-c", "0.1", "--k-c", "1"],
                                     ["tune", "--trials", "1"]])
def test_an_unknown_objective_exits_2_in_one_line(tmp_path, capsys, command):
    with pytest.raises(SystemExit) as exc:
        main([*command, "--objective", "speed", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--objective" in err[0] and "'tracking'" in err[0]
    assert not (tmp_path / "x").exists()


def test_run_sweep_refuses_an_unknown_objective_before_writing(tmp_path):
    with pytest.raises(ConfigError, match="objective"):
        run_sweep("paper-experiment", tmp_path / "x", [0.1], [1.0], objective="speed")
    assert not (tmp_path / "x").exists()
