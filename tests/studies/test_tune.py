"""`vision-transport tune`: Optuna ask/tell over the batch service, resumed from SQLite."""

from __future__ import annotations

import json

import pytest

from vision_transport.config import load_scenario
from vision_transport.studies.batch import Backend
from vision_transport.studies.tune import format_tune, run_tune

# The goal 0.6 m ahead and 0.5 s of settling: the runs reach it, so trials can be feasible.
FAST = ["plant.model=ideal", "camera.width_px=320", "camera.height_px=240", "scenario.duration_s=3",
        "goal.x_m=0.6", "goal.y_m=0", "scenario.settle_s=0.5"]


@pytest.mark.slow
def test_tune_resumes_from_its_sqlite_storage(tmp_path):
    pytest.importorskip("optuna")
    first = run_tune("paper-sim", tmp_path, trials=2, seeds=1, overrides=FAST)
    assert len(first.trials) == 2 and (tmp_path / "tune.db").exists()
    dirs = sorted(p.name for p in (tmp_path / "runs").iterdir())
    second = run_tune("paper-sim", tmp_path, trials=4, seeds=1, overrides=FAST,
                      backend=Backend(jobs=2))
    assert len(second.trials) == 4
    # The first two trials were loaded, not run again; two new gain pairs were tried.
    assert [t["number"] for t in second.trials][:2] == [t["number"] for t in first.trials]
    later = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert set(dirs) < set(later) and len(later) == 4
    assert second.best is not None and second.fresh is not None
    assert second.fresh_seeds == [1] and second.seeds == [0]
    best = load_scenario(str(tmp_path / "best.toml"))
    assert best.camera.k_c == pytest.approx(second.best["k_c"])
    assert not best.variation.enabled  # a scenario file as the scenario has it
    half_fov = 0.5 * 70.0 * 3.141592653589793 / 180
    assert all(0 <= t["delta_c_rad"] < half_fov for t in second.trials)
    data = json.loads((tmp_path / "tune.json").read_text())
    assert data["best_fresh"]["n_seeds"] == 1 and len(data["trials"]) == 4
    assert (tmp_path / "pareto.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(("argv", "fragment"), [
    (["--trials", "2", "--k-c-range", "2", "1"], "k-c-range"),
    (["--trials", "0"], "must be > 0"),
    (["--trials", "2", "--set", "camera.delta=1"], "camera.delta"),
])
def test_bad_tune_values_exit_2_with_one_line(tmp_path, capsys, argv, fragment):
    from vision_transport.cli import main

    pytest.importorskip("optuna")
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["tune", "open-field", *argv, "--out", str(tmp_path / "t")]))
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]
    assert not (tmp_path / "t").exists()


@pytest.mark.slow
def test_a_tune_resumed_with_another_objective_retells_its_trials(tmp_path):
    pytest.importorskip("optuna")
    first = run_tune("paper-sim", tmp_path, trials=2, seeds=1, overrides=FAST,
                     objective="tag-loss")
    assert first.objective.name == "tag-loss" and first.warnings == ()
    assert [t["value"] for t in first.trials] == [
        t["worst_follower_tag_loss_rate_mean"] for t in first.trials]
    second = run_tune("paper-sim", tmp_path, trials=2, seeds=1, overrides=FAST)
    # The same gains, told again under tracking from their stored runs: nothing re-run.
    assert second.objective.name == "tracking" and second.resumed == 2
    assert [(t["delta_c_rad"], t["k_c"]) for t in second.trials] == [
        (t["delta_c_rad"], t["k_c"]) for t in first.trials]
    assert [t["value"] for t in second.trials] == [
        t["worst_follower_tracking_error_rms_m_mean"] for t in second.trials]
    assert second.warnings == ("objective 'tag-loss' -> 'tracking': the gains completed "
                               "before are told again from their stored runs, recomputed",)
    data = json.loads((tmp_path / "tune.json").read_text())
    assert data["objective"]["name"] == "tracking" and data["plant"] == "ideal"
    assert 'objective = "tracking"' in (tmp_path / "study.toml").read_text()
    lines = format_tune(second)
    assert lines[0].startswith("objective: tracking, worst-follower true tracking-error RMS "
                               "(m)")
    assert second.best is not None   # the runs reach the goal 0.6 m ahead
    assert "best by tracking" in lines[2] and " m [" in lines[2]
    assert "--objective tracking" in (tmp_path / "best.toml").read_text().splitlines()[0]
