"""The studies service: results in input order, resume, failures named, missing extras."""

from __future__ import annotations

import json
import tomllib

import pytest

from vision_transport.config import dump_toml, load_scenario
from vision_transport.errors import ConfigError, VisionTransportError
from vision_transport.studies.batch import (
    PRE_PLANT_NOTE,
    Backend,
    RunTask,
    finished_summary,
    require_extra,
    run_batch,
)

TINY = ("camera.width_px=160", "camera.height_px=120", "scenario.duration_s=0.2")


def test_two_processes_keep_input_order_and_resume(tmp_path):
    tasks = [RunTask("open-field", (*TINY, f"scenario.seed={s}"), str(tmp_path / f"s{s}"))
             for s in (2, 0, 1)]
    first = run_batch(tasks, Backend(jobs=2), progress=False)
    assert [r.summary["seed"] for r in first] == [2, 0, 1]
    assert not any(r.resumed for r in first)
    again = run_batch(tasks, Backend(jobs=1), progress=False,
                      objective=lambda r: r.summary["tag_loss_rate"])
    assert all(r.resumed for r in again)
    assert [r.summary for r in again] == [r.summary for r in first]


def test_bad_task_fails_before_anything_runs(tmp_path):
    tasks = [RunTask("open-field", TINY, str(tmp_path / "a")),
             RunTask("open-field", ("camera.k_c=-1",), str(tmp_path / "b"))]
    with pytest.raises(ConfigError, match="camera.k_c"):
        run_batch(tasks, progress=False)
    assert not (tmp_path / "a").exists()


def _boom(summary, run_dir):
    raise RuntimeError("measure broke")


def test_a_failed_run_names_its_task(tmp_path):
    task = RunTask("open-field", TINY, str(tmp_path / "a"), label="the-run")
    with pytest.raises(VisionTransportError, match="the-run: run failed: measure broke"):
        run_batch([task], measure=_boom, progress=False)


def test_missing_extra_is_one_line_naming_it():
    with pytest.raises(ConfigError) as exc:
        require_extra("no_such_module_xyz", "the Dask backend")
    text = str(exc.value)
    assert "pip install vision-transport[studies]" in text and "\n" not in text


def test_backend_checks():
    with pytest.raises(ConfigError):
        Backend(jobs=0)
    with pytest.raises(ConfigError):
        Backend(scheduler="tcp://h:1", dask_workers=2)
    assert Backend(dask_workers=3).parallelism == 3 and Backend().describe() == "local, 1 process"


def _finished_run(tmp_path, scenario_text: str):
    run = tmp_path / "run"
    run.mkdir()
    (run / "scenario.toml").write_text(scenario_text, encoding="utf-8")
    (run / "summary.json").write_text(json.dumps({"warnings": []}), encoding="utf-8")
    return run


def _without_plant(text: str) -> str:
    import tomli_w

    data = tomllib.loads(text)
    del data["plant"]
    return tomli_w.dumps(data)


def test_a_run_from_before_the_plant_resumes_as_ideal_and_says_so(tmp_path):
    # The built-in's own plant is the drive plant: a run from before [plant] is a run of
    # it with the ideal plant, whatever the ideal plant's unread keys (leader_fix) say.
    text = dump_toml(load_scenario("paper-experiment", ["plant.model=ideal"]))
    run = _finished_run(tmp_path, _without_plant(text))
    summary = finished_summary(run, text)
    assert summary is not None and summary["warnings"] == [PRE_PLANT_NOTE]
    assert finished_summary(run, dump_toml(load_scenario(
        "paper-experiment", ["plant.model=diff_drive"]))) is None


def test_a_run_of_another_scenario_does_not_resume(tmp_path):
    text = dump_toml(load_scenario("paper-experiment"))
    run = _finished_run(tmp_path, _without_plant(dump_toml(load_scenario(
        "paper-experiment", ["camera.k_c=2.0"]))))
    assert finished_summary(run, text) is None
    (tmp_path / "same").mkdir()
    assert finished_summary(_finished_run(tmp_path / "same", text), text) == {"warnings": []}
