"""A study folder records its plant: study.toml's [plant], sweep.json's ``plant``; a
resume with another plant runs its runs again and says so; a study from before the
plant resumes as the ideal plant and says so."""

from __future__ import annotations

import json
import tomllib

import tomli_w

from vision_transport.config import load_scenario, to_dict
from vision_transport.studies.manifest import plant_notes
from vision_transport.studies.sweep import run_sweep

TINY = ["plant.model=ideal", "camera.width_px=160", "camera.height_px=120",
        "scenario.duration_s=0.3"]
POINT = {"delta_c": [0.4], "k_c": [1.0], "seeds": 1}


def _strip_plant(path):
    """Rewrite a TOML file as it was before [plant] (and before study.toml's objective)."""
    data = tomllib.loads(path.read_text())
    data.pop("plant", None)
    data.get("study", {}).pop("plant", None)
    data.get("study", {}).pop("objective", None)
    path.write_text(tomli_w.dumps(data))


def test_the_study_names_its_plant_and_a_changed_plant_reruns(tmp_path):
    first = run_sweep("paper-experiment", tmp_path, overrides=TINY, **POINT)
    study = tomllib.loads((tmp_path / "study.toml").read_text())
    assert study["plant"]["model"] == "ideal" and study["study"]["plant"] == "ideal"
    assert first.plant == "ideal" and first.warnings == ()
    other = run_sweep("paper-experiment", tmp_path,
                      overrides=[*TINY, "plant.model=diff_drive"], **POINT)
    assert other.resumed == 0   # as for any changed key: run again, not read back
    assert other.plant == "diff_drive" and len(other.warnings) == 1
    assert "plant.model 'ideal' -> 'diff_drive'" in other.warnings[0]
    assert "run again" in other.warnings[0]
    assert tomllib.loads((tmp_path / "study.toml").read_text())["plant"]["model"] == \
        "diff_drive"
    data = json.loads((tmp_path / "sweep.json").read_text())
    assert data["plant"] == "diff_drive" and data["warnings"] == list(other.warnings)
    run = json.loads((tmp_path / "runs" / "dc0.4_kc1" / "seed0" / "summary.json").read_text())
    assert run["plant"]["model"] == "diff_drive"


def test_a_study_from_before_the_plant_resumes_as_ideal_and_says_so(tmp_path):
    run_sweep("paper-experiment", tmp_path, overrides=TINY, **POINT)
    _strip_plant(tmp_path / "study.toml")
    _strip_plant(tmp_path / "runs" / "dc0.4_kc1" / "seed0" / "scenario.toml")
    again = run_sweep("paper-experiment", tmp_path, overrides=TINY, objective="tag-loss",
                      **POINT)
    assert again.resumed == 1 and again.plant == "ideal"
    assert again.warnings == (
        "resumed as plant.model = 'ideal': study.toml predates the [plant] table, so its "
        "runs ran the ideal plant",
        "1 of 1 runs resumed as plant.model = 'ideal': their scenario.toml predates the "
        "[plant] table")
    # study.toml now names the plant; the run directory still predates it.
    assert tomllib.loads((tmp_path / "study.toml").read_text())["plant"]["model"] == "ideal"


def test_plant_notes_without_running():
    ideal = load_scenario("paper-experiment", ["plant.model=ideal"])
    drive = load_scenario("paper-experiment", ["plant.model=diff_drive"])
    assert plant_notes(None, drive) == []
    assert plant_notes({"study": {}}, ideal)[0].startswith("resumed as plant.model = 'ideal'")
    assert "with plant.model = 'diff_drive' its runs are run again" in \
        plant_notes({"study": {}}, drive)[0]
    stored = {"plant": {"model": "ideal", "alpha1": 1e-4}}
    assert plant_notes({"plant": to_dict(drive.plant)}, drive) == []
    assert "plant.model 'ideal' -> 'diff_drive'" in plant_notes(stored, drive)[0]
