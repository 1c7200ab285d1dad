"""`vision-transport sweep`: a study folder over gains x seeds, identical on the local and
the Dask backend, resumable run by run; bad input exits 2 in one line."""

from __future__ import annotations

import csv
import io
import json

import pytest

from vision_transport.cli import main
from vision_transport.studies.batch import Backend
from vision_transport.studies.sweep import run_sweep

# paper-experiment (two followers), 320x240, 1 s simulated: 8 runs of ~1 s each.
FAST = ["camera.width_px=320", "camera.height_px=240", "scenario.duration_s=1.0"]
GRID = {"delta_c": [0.1, 0.4], "k_c": [0.5, 2.0], "seeds": 2}
VOLATILE = {"wall_time_s", "run_dir"}


def _rows(folder):
    rows = list(csv.DictReader(io.StringIO((folder / "sweep.csv").read_text())))
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "local"
    result = run_sweep("paper-experiment", out, overrides=FAST, **GRID)
    return out, result


def test_study_folder_has_runs_rows_intervals_and_heatmaps(local_sweep):
    out, result = local_sweep
    assert (out / "study.toml").exists()
    study = (out / "study.toml").read_text()
    assert "[variation]" in study and "enabled = true" in study
    rows = _rows(out)
    assert [r["kind"] for r in rows] == ["run"] * 8 + ["mean", "lo", "hi"] * 4
    runs = [r for r in rows if r["kind"] == "run"]
    assert [(r["point"], r["seed"]) for r in runs[:2]] == [("dc0.1_kc0.5", "0"),
                                                             ("dc0.1_kc0.5", "1")]
    for r in runs:
        assert 0.0 <= float(r["worst_follower_tag_loss_rate"]) <= 1.0
        assert float(r["pan_effort_rad"]) >= 0.0
    for p in result.points:
        lo, mean, hi = (p[f"worst_follower_tag_loss_rate_{k}"] for k in ("lo", "mean", "hi"))
        assert lo <= mean <= hi and p["n_seeds"] == 2
    assert (out / "runs" / "dc0.4_kc2" / "seed1" / "summary.json").exists()
    for name in ("worst_follower_tag_loss", "pan_effort"):
        assert (out / "heatmaps" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    data = json.loads((out / "sweep.json").read_text())
    assert len(data["runs"]) == 8 and len(data["points"]) == 4
    # Seeds differ in their initial conditions, not only in noise.
    s0 = json.loads((out / "runs" / "dc0.1_kc0.5" / "seed0" / "summary.json").read_text())
    s1 = json.loads((out / "runs" / "dc0.1_kc0.5" / "seed1" / "summary.json").read_text())
    assert s0["initial_conditions"] != s1["initial_conditions"]


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_rows(local_sweep, tmp_path):
    pytest.importorskip("distributed")
    out, _ = local_sweep
    run_sweep("paper-experiment", tmp_path / "dask", overrides=FAST,
              backend=Backend(dask_workers=2), **GRID)
    assert _rows(tmp_path / "dask") == _rows(out)


def test_resume_reruns_exactly_the_run_without_summary(local_sweep):
    out, _ = local_sweep
    before = _rows(out)
    (out / "runs" / "dc0.4_kc0.5" / "seed1" / "summary.json").unlink()
    result = run_sweep("paper-experiment", out, overrides=FAST, **GRID)
    assert result.resumed == 7
    assert _rows(out) == before
    # A run whose scenario.toml differs (here: another duration) is not taken as done.
    other = run_sweep("paper-experiment", out, overrides=[*FAST, "scenario.duration_s=0.5"],
                      delta_c=[0.1], k_c=[0.5], seeds=1)
    assert other.resumed == 0


def test_no_variation_runs_the_scenario_as_it_is(tmp_path):
    result = run_sweep("paper-experiment", tmp_path, delta_c=[0.4], k_c=[1.0],
                       seeds=[3], overrides=[*FAST, "scenario.duration_s=0.2"],
                       variation=False)
    summary = json.loads((tmp_path / "runs" / "dc0.4_kc1" / "seed3" / "summary.json")
                         .read_text())
    assert "initial_conditions" not in summary and result.seeds == [3]
    assert "enabled = false" in (tmp_path / "study.toml").read_text()


@pytest.mark.parametrize(("argv", "fragment"), [
    (["--delta-c", "0.1", "--k-c", "-1"], "camera.k_c"),
    (["--delta-c", "0:1", "--k-c", "1"], "A:B:N"),
    (["--delta-c", "0.1", "--k-c", "1", "--seeds", "0"], "must be > 0"),
    (["--delta-c", "0.1", "--k-c", "1", "--jobs", "x"], "expected an integer"),
    (["--delta-c", "0.1", "--k-c", "1", "--set", "camera.k=1"], "camera.k"),
    (["--delta-c", "0.1", "--k-c", "1", "--seeds", "1,1"], "distinct seeds"),
    (["--delta-c", "0.1", "--k-c", "1", "--scheduler", "tcp://h:1", "--dask-workers", "2"],
     "not allowed with"),
])
def test_bad_values_exit_2_with_one_line(tmp_path, capsys, argv, fragment):
    with pytest.raises(SystemExit) as exc:
        code = main(["sweep", "open-field", *argv, "--out", str(tmp_path / "s")])
        raise SystemExit(code)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]
    assert not (tmp_path / "s").exists()


def test_sweep_cli_prints_the_table(tmp_path, capsys):
    code = main(["sweep", "paper-experiment", "--delta-c", "0.4", "--k-c", "1:1:1",
                 "--seeds", "1", "--duration", "0.2", "--no-progress", "--out",
                 str(tmp_path / "s"), "--set", "camera.width_px=160",
                 "--set", "camera.height_px=120"])
    assert code == 0
    out = capsys.readouterr().out
    assert "worst f loss" in out and "best feasible" in out
