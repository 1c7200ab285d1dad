"""What a study runs and how a finished run is recognised: a task (scenario, overrides,
run directory), its result, and the resume rule (a run directory whose summary.json
exists and whose scenario.toml, as today's loader reads it, equals the resolved scenario
is read back, not run)."""

from __future__ import annotations

import json
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vision_transport.config import dump_toml, from_dict, load_scenario
from vision_transport.errors import ConfigError


@dataclass(frozen=True)
class RunTask:
    """One run of a batch.

    Attributes:
        spec: built-in scenario name or .toml path.
        overrides: ``KEY=VALUE`` strings, applied in order (the seed among them).
        run_dir: the run directory.
        label: a short name for progress and errors (default: the run directory).
    """

    spec: str
    overrides: tuple[str, ...]
    run_dir: str
    label: str = ""


@dataclass(frozen=True)
class RunResult:
    """What one task gave: its summary.json, the measure's figures, and whether it was
    read back from a finished run directory instead of run."""

    task: RunTask
    summary: dict[str, Any]
    extra: dict[str, Any] = field(default_factory=dict)
    resumed: bool = False


def resolved_text(task: RunTask) -> str:
    """The resolved scenario of ``task`` as scenario.toml text (raises ConfigError)."""
    return dump_toml(load_scenario(task.spec, list(task.overrides)))


#: What a run directory written before ``[plant]`` existed ran with: the ideal plant.
PRE_PLANT_NOTE = ("resumed as plant.model = 'ideal': its scenario.toml predates the "
                  "[plant] table")


def _read_today(stored_text: str) -> str | None:
    """``stored_text`` (a run directory's scenario.toml) as the loader reads it now,
    written out again; None when it no longer loads. Keys added since take their
    defaults, which reproduce what the run did (the table ``[plant]`` among them: a run
    made before it ran exactly as the ideal plant runs now, :data:`PRE_PLANT_NOTE`), and
    keys removed since are dropped at the value that did nothing
    (:data:`~vision_transport.config.faults.REMOVED_FAULT_KEYS`); a removed key at any
    other value is a run that cannot be made now, so it does not resume."""
    try:
        return dump_toml(from_dict(tomllib.loads(stored_text), "scenario.toml",
                                   keep_duration=True))
    except (ConfigError, ValueError):
        return None


def _ideal_canonical(text: str | None) -> dict[str, Any] | None:
    """``text`` (a scenario.toml) parsed, without its ``[plant]`` table when that table
    says the ideal plant, which reads none of its other keys (``leader_fix``, the wheel
    geometry): two ideal-plant scenarios that differ only there run the same; None for
    None or a plant that is not ideal."""
    if text is None:
        return None
    data = tomllib.loads(text)
    if data.get("plant", {}).get("model", "ideal") != "ideal":
        return None
    data.pop("plant", None)
    return data


def _same_run(stored: str, scenario_text: str) -> bool:
    """Whether a stored scenario.toml is a run of ``scenario_text``: equal, or equal once
    read by today's loader (:func:`_read_today`), both up to an ideal plant's unread keys
    (:func:`_ideal_canonical`)."""
    if stored == scenario_text:
        return True
    today = _read_today(stored)
    if today == scenario_text:
        return True
    want = _ideal_canonical(scenario_text)
    return want is not None and _ideal_canonical(today) == want


def finished_summary(run_dir: Path | str, scenario_text: str) -> dict[str, Any] | None:
    """The summary of a finished run of exactly this scenario, else None: its stored
    scenario.toml equals ``scenario_text``, or does once read by today's loader
    (:func:`_read_today`). A run made before ``[plant]`` existed counts as one with the
    ideal plant, and its summary's ``warnings`` say so (:data:`PRE_PLANT_NOTE`)."""
    run_dir = Path(run_dir)
    try:
        stored = (run_dir / "scenario.toml").read_text(encoding="utf-8")
        if not _same_run(stored, scenario_text):
            return None
        summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
        pre_plant = "plant" not in tomllib.loads(stored)
    except (OSError, ValueError):
        return None
    if pre_plant:
        summary["warnings"] = [*summary.get("warnings", []), PRE_PLANT_NOTE]
    return summary


def check_tasks(tasks: Iterable[RunTask]) -> None:
    """Load every task's scenario with its overrides, so that bad input fails before a
    study makes its folder (ConfigError naming the file and key)."""
    for task in tasks:
        load_scenario(task.spec, list(task.overrides))


def require_new_study(out_dir: Path, resume: bool) -> None:
    """Refuse to start a study in a folder that already holds one, unless resuming.

    Raises:
        ConfigError: ``out_dir/study.toml`` exists and ``resume`` is False.
    """
    if (Path(out_dir) / "study.toml").exists() and not resume:
        raise ConfigError(str(out_dir), "", "already holds a study: pass --resume to continue "
                          "it, or choose another --out")
