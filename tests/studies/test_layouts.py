"""`vision-transport layouts` and `scenarios --generate` at tiny scale: the study folder,
resume run by run, the generated scenario file, and bad input exiting 2 in one line."""

from __future__ import annotations

import json

import pytest

from tests.studies.rows import study_rows as _rows
from vision_transport.cli import main
from vision_transport.config import load_scenario
from vision_transport.errors import ConfigError
from vision_transport.studies.layouts import format_layouts, run_layouts

# paper-experiment robots, 160x120, short goals in a small field, 3 s simulated.
FAST = ["camera.width_px=160", "camera.height_px=120", "scenario.duration_s=3.0",
        "layout.goal_distance_min_m=5", "layout.goal_distance_max_m=6",
        "layout.obstacles_min=1", "layout.obstacles_max=3", "layout.clear_start_m=1.5",
        "layout.clear_goal_m=0.5"]
STUDY = {"count": 2, "seeds": 1, "sensing": ["camera", "ideal"]}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("layouts") / "study"
    return out, run_layouts("paper-experiment", out, overrides=FAST, **STUDY)


def test_study_folder_has_runs_results_summary_and_gallery(study):
    out, result = study
    assert "kind = \"layouts\"" in (out / "study.toml").read_text()
    rows = _rows(out)
    assert [(r["sensing"], r["layout"], r["seed"]) for r in rows] == [
        ("camera", "0", "0"), ("camera", "1", "0"), ("ideal", "0", "0"), ("ideal", "1", "0")]
    for r in rows:
        # 3 s is too short for any goal: every run fails, and is classified.
        assert r["success"] == "0" and r["failure_class"] == "leader_stuck_or_timeout"
        assert float(r["passage_m"]) >= result.widths["min_m"] - 0.15
    run_dir = out / "runs" / "ideal" / "layout001" / "seed0"
    assert (run_dir / "summary.json").exists()
    # The run's scenario holds the drawn layout and reruns without the generator.
    sc = load_scenario(str(run_dir / "scenario.toml"))
    assert sc.layout.kind == "file" and sc.layout.seed == 1 and sc.sensing.mode == "ideal"
    assert sc == load_scenario("paper-experiment", [
        *[o for o in FAST], "variation.enabled=true", "layout.kind=random", "layout.seed=1",
        "scenario.seed=0", "sensing.mode=ideal"])
    data = json.loads((out / "summary.json").read_text())
    cam = data["modes"]["camera"]
    assert cam["runs"] == 2 and cam["successes"] == 0 and cam["success_rate"] == 0.0
    assert 0.0 == cam["success_rate_lo"] < cam["success_rate_hi"] < 1.0  # Wilson, not 0-width
    assert cam["failures"]["leader_stuck_or_timeout"] == 2
    assert data["modes"]["ideal"]["median_worst_follower_tag_loss_rate"] == 0.0
    assert [x["layout"] for x in data["layouts"]] == [0, 1]
    assert (out / "gallery.png").read_bytes()[:4] == b"\x89PNG"


def test_resume_reruns_exactly_the_run_without_summary(study):
    out, _ = study
    before = _rows(out)
    (out / "runs" / "camera" / "layout000" / "seed0" / "summary.json").unlink()
    with pytest.raises(ConfigError, match="--resume"):
        run_layouts("paper-experiment", out, overrides=FAST, **STUDY)
    result = run_layouts("paper-experiment", out, overrides=FAST, resume=True, **STUDY)
    assert result.resumed == 3
    assert _rows(out) == before


def test_generate_writes_a_plain_scenario_file(tmp_path, capsys):
    out = tmp_path / "gen" / "lab3.toml"
    assert main(["scenarios", "--generate", "paper-experiment", "--layout-seed", "3",
                 "--set", "layout.min_gap_m=0.2", "--out", str(out)]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith(f"wrote {out}: layout 3") and "\n" not in line
    sc = load_scenario(str(out))
    assert sc.layout.kind == "file" and sc.layout.min_gap_m == 0.2
    assert sc == load_scenario("paper-experiment", ["layout.min_gap_m=0.2",
                                                    "layout.kind=random", "layout.seed=3"])
    assert [p.name for p in out.parent.iterdir()] == ["lab3.toml"]  # no temp file left


@pytest.mark.parametrize(("argv", "fragment"), [
    (["scenarios", "--generate", "paper-sim", "--out", "{tmp}/x.toml", "--set",
      "layout.corridor_m=2"], "layout.corridor_m"),
    (["scenarios", "--generate", "paper-sim"], "--generate needs --out"),
    (["scenarios", "--generate", "paper-sin", "--out", "{tmp}/x.toml"], "unknown scenario"),
    (["scenarios", "--generate", "paper-sim", "--out", "{tmp}/x.txt"], "must end in .toml"),
    (["scenarios", "--layout-seed", "2"], "--generate"),
    (["layouts", "paper-experiment", "--count", "2", "--out", "{tmp}/study", "--set",
      "layout.radius_min_m=2", "--set", "layout.radius_max_m=1"], "layout.radius_max_m"),
    (["layouts", "paper-experiment", "--count", "2", "--out", "{tmp}/study", "--set",
      "camera.k=1"], "camera.k"),
    (["layouts", "paper-experiment", "--count", "0", "--out", "{tmp}/study"], "--count"),
    (["layouts", "paper-experiment", "--count", "1", "--sensing", "lidar",
      "--out", "{tmp}/study"], "--sensing"),
    (["layouts", "paper-experiment", "--out", "{tmp}/study"], "--count"),
    (["layouts", "paper-experiment", "--count", "1", "--family", "narrow", "--set",
      "layout.narrow_margin_m=0.5", "--out", "{tmp}/study"], "layout.narrow_margin_m"),
    (["layouts", "paper-experiment", "--worlds", "{tmp}", "--out", "{tmp}/study"],
     "--worlds"),
    (["layouts", "--worlds", "{tmp}", "--out", "{tmp}/study"], "no .toml scenario file"),
])
def test_bad_input_exits_2_in_one_line_and_writes_nothing(tmp_path, capsys, argv, fragment):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert fragment in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_mode_aggregate_reports_the_successes_smoothness():
    from vision_transport.studies.layouts import aggregate_mode

    def row(success, w, v, p2):
        return {"success": success, "failure_class": "" if success else "collision",
                "worst_follower_tag_loss_rate": 0.0, "long_tag_loss": False,
                "entered_band": False, "max_omega_sign_changes_per_s": w,
                "max_v_sign_changes_per_s": v, "period2": p2}

    a = aggregate_mode([row(True, 0.3, 0.1, False), row(True, 0.8, 0.05, True),
                        row(False, 9.0, 9.0, True)])
    assert a["successes"] == 2
    assert a["success_max_omega_sign_changes_per_s"] == 0.8  # the failure is not counted
    assert a["success_max_v_sign_changes_per_s"] == 0.1
    assert a["success_period2_runs"] == 1


def test_family_study_records_family_and_draws_its_worlds(tmp_path):
    out = tmp_path / "wall"
    result = run_layouts("paper-experiment", out, count=2, seeds=1, sensing=["ideal"],
                         overrides=[*FAST, "layout.family=wall"])
    assert [x["family"] for x in result.layouts] == ["wall", "wall"]
    data = json.loads((out / "summary.json").read_text())
    assert data["family"] == "wall" and data["redrawn"] == sum(
        x["redraws"] for x in data["layouts"])
    sc = load_scenario(str(out / "runs" / "ideal" / "layout001" / "seed0" / "scenario.toml"))
    assert sc.scenario.name == "paper-experiment-wall-layout1" and len(sc.obstacles) == 2
    assert (out / "layouts.png").read_bytes()[:4] == b"\x89PNG"
    assert "wall layouts" in format_layouts(result)[0]
    # Each row says what the run's robots were: paper-experiment's two, no side panels.
    assert [(r["followers"], r["side_panels"]) for r in result.runs] == [(2, False)] * 2
    assert format_layouts(result)[-1] == "tag.side_panels on in 0 of 2 runs"


def test_a_hexagon_crowd_study_says_its_leader_carries_the_side_panels(tmp_path):
    result = run_layouts("paper-experiment", tmp_path / "hex", count=1, seeds=1,
                         sensing=["ideal"], overrides=[
                             *FAST, "layout.family=crowd", "layout.crowd_formation=hexagon5"])
    assert [(r["followers"], r["side_panels"]) for r in result.runs] == [(5, True)]
    assert result.modes["ideal"]["side_panel_runs"] == 1
    assert format_layouts(result)[-1] == "tag.side_panels on in 1 of 1 runs"


def test_worlds_folder_runs_every_file_and_names_the_broken_one(tmp_path, capsys):
    worlds = tmp_path / "worlds"
    worlds.mkdir()
    for seed in (1, 2):
        assert main(["scenarios", "--generate", "paper-experiment", "--layout-seed",
                     str(seed), "--out", str(worlds / f"lab{seed}.toml")]) == 0
    (worlds / "broken.toml").write_text('[camera]\nhfov_dge = 60.0\n')
    out = tmp_path / "study"
    code = main(["layouts", "--worlds", str(worlds), "--sensing", "ideal", "--duration", "2",
                 "--no-progress", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0
    assert "skipped" in text and "broken.toml" in text and "camera.hfov_dge" in text
    rows = _rows(out)
    assert [(r["layout"], r["seed"]) for r in rows] == [("lab1", "0"), ("lab2", "0")]
    assert (out / "runs" / "ideal" / "lab2" / "seed0" / "summary.json").exists()
    data = json.loads((out / "summary.json").read_text())
    assert [x["file"] for x in data["skipped"]] == [str(worlds / "broken.toml")]
    assert data["split"] == "file" and data["modes"]["ideal"]["runs"] == 2


def test_run_with_a_family_draws_a_layout(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "paper-experiment", "--family", "wall", "--duration", "0.2",
                 "--no-plots", "--set", "sensing.mode=ideal", "--out", str(out)]) == 0
    sc = load_scenario(str(out / "scenario.toml"))
    assert sc.scenario.name == "paper-experiment-wall-layout0" and len(sc.obstacles) == 2
