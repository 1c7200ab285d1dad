"""`vision-transport faults` at tiny scale: the study folder, resume, presets on the
command line, and bad input exiting 2 in one line."""

from __future__ import annotations

import json

import pytest

from tests.studies.rows import study_rows as _rows
from vision_transport.cli import main
from vision_transport.studies.faults import FAULT_CASES, case_overrides, run_faults

FAST = ["camera.width_px=160", "camera.height_px=120", "scenario.duration_s=1.5"]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("faults") / "study"
    return out, run_faults("paper-experiment", out, seeds=2, fault_seeds=1,
                           cases=["none", "camera_drop"], overrides=FAST)


def test_fault_table_folder(study):
    out, result = study
    assert 'kind = "faults"' in (out / "study.toml").read_text()
    rows = _rows(out)
    assert [(r["case"], r["seed"]) for r in rows] == [
        ("preset:harsh", "0"), ("preset:harsh", "1"), ("none", "0"), ("camera_drop", "0")]
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["cases"]) == ["preset:harsh", "none", "camera_drop"]
    harsh = summary["cases"]["preset:harsh"]
    assert harsh["runs"] == 2 and 0.0 <= harsh["success_rate_lo"] <= harsh["success_rate_hi"]
    assert set(harsh["violated_steps"]) >= {"obstacle_distance", "formation_scale"}
    # The faults acted and were counted; the reference run had none.
    by_case = {r["case"]: r for r in rows}
    assert int(by_case["preset:harsh"]["fault_events"]) > 0
    assert by_case["none"]["fault_events"] == "0"
    run = out / "runs" / "preset_harsh" / "seed0"
    assert (run / "faults.csv").exists() and (run / "summary.json").exists()
    assert "occlusion_period_s = 20.0" in (run / "scenario.toml").read_text()


def test_fault_table_resumes(study):
    out, first = study
    before = _rows(out)
    (out / "runs" / "none" / "seed0" / "summary.json").unlink()
    again = run_faults("paper-experiment", out, seeds=2, fault_seeds=1,
                       cases=["none", "camera_drop"], overrides=FAST, resume=True)
    assert again.resumed == 3
    assert _rows(out) == before             # the re-run gives the same row (same seed)
    assert [r["success"] for r in again.runs] == [r["success"] for r in first.runs]


def test_every_case_resolves():
    from vision_transport.config import load_scenario

    for case in FAULT_CASES:
        sc = load_scenario("paper-sim", case_overrides(case, "harsh"))
        assert sc.faults.active == (case not in ("none", "lidar_noise"))


def test_bad_fault_input_exits_2_in_one_line(tmp_path, capsys):
    for argv in (["faults", "--case", "bogus", "--out", str(tmp_path / "a")],
                 ["faults", "--faults-preset", "nope", "--out", str(tmp_path / "b")],
                 ["run", "--preset", "harsch", "--out", str(tmp_path / "c")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "Traceback" not in err[0]
    assert "did you mean 'harsh'" in err[0]
    assert not (tmp_path / "a").exists() and not (tmp_path / "c").exists()
