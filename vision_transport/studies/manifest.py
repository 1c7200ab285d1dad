"""A study folder's ``study.toml``: what was asked, the runs' ``[variation]`` and
``[plant]``, and what a resume says when the folder was made otherwise.

``study.toml`` is written first, before any run, and again on every resume (so it always
describes the last invocation). A resume reads the stored one first and compares:

- the plant: a run is resumed only when its ``scenario.toml`` equals the resolved
  scenario (:mod:`vision_transport.studies.tasks`), so with another ``--set plant.*`` the
  study's runs are run again, as for any other changed key; the note says so. A folder
  whose ``study.toml`` has no ``[plant]`` predates the plant: its runs ran the ideal
  plant, and resumed with the ideal plant (the default) they are read back, the note
  saying that the study resumed as ``plant.model = 'ideal'``;
- the objective (``[study] objective``; a folder without one was tuned on tag loss):
  figures are recomputed from the stored runs' summaries, and the note says so.
"""

from __future__ import annotations

import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vision_transport.config import Scenario, to_dict
from vision_transport.eval.rundir.writer import atomic_write_text, json_safe
from vision_transport.studies.objectives import LEGACY_OBJECTIVE
from vision_transport.studies.tasks import PRE_PLANT_NOTE, RunResult

STUDY_TOML = "study.toml"


def write_study_toml(path: Path, body: dict[str, Any], sc: Scenario) -> None:
    """``study.toml``: ``[study]`` = ``body``, ``[variation]`` and ``[plant]`` = the
    runs' tables."""
    import tomli_w

    data = {"study": json_safe(body), "variation": to_dict(sc.variation),
            "plant": to_dict(sc.plant)}
    atomic_write_text(path, tomli_w.dumps(data))


def read_study_toml(out_dir: Path) -> dict[str, Any] | None:
    """The stored ``study.toml`` of ``out_dir``, parsed; None without one (or unreadable:
    the study then starts as new, and its runs still resume run by run)."""
    try:
        return tomllib.loads((Path(out_dir) / STUDY_TOML).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def plant_notes(previous: dict[str, Any] | None, sc: Scenario) -> list[str]:
    """What resuming the study ``previous`` with the plant of ``sc`` means (none for a
    new study or the same plant)."""
    if previous is None:
        return []
    model = sc.plant.model
    stored = previous.get("plant")
    if stored is None:
        if sc.plant.ideal:
            return ["resumed as plant.model = 'ideal': study.toml predates the [plant] "
                    "table, so its runs ran the ideal plant"]
        return [f"study.toml predates the [plant] table (its runs ran the ideal plant): "
                f"with plant.model = {model!r} its runs are run again"]
    current = to_dict(sc.plant)
    if sc.plant.ideal and stored.get("model") == "ideal":
        return []  # the ideal plant reads none of the other keys
    changed = [k for k in current if stored.get(k) != current[k]]
    if not changed:
        return []
    what = ", ".join(f"plant.{k} {stored.get(k)!r} -> {current[k]!r}" for k in changed[:3])
    more = f" and {len(changed) - 3} more" if len(changed) > 3 else ""
    return [f"the plant differs from the stored study's ({what}{more}): runs whose "
            "scenario.toml differs are run again"]


def stored_objective(previous: dict[str, Any] | None) -> str | None:
    """The objective the stored study was run with (None for a new study)."""
    if previous is None:
        return None
    return str(previous.get("study", {}).get("objective", LEGACY_OBJECTIVE))


def objective_note(previous: dict[str, Any] | None, objective: str,
                   what: str = "every figure recomputed from the stored runs' summaries"
                   ) -> list[str]:
    """A note when the stored study had another objective, saying ``what`` follows."""
    before = stored_objective(previous)
    if before is None or before == objective:
        return []
    return [f"objective {before!r} -> {objective!r}: {what}"]


def pre_plant_runs_note(results: Sequence[RunResult]) -> list[str]:
    """A note counting the runs read back as the ideal plant because their
    ``scenario.toml`` predates ``[plant]`` (:data:`PRE_PLANT_NOTE`)."""
    n = sum(r.resumed and PRE_PLANT_NOTE in r.summary.get("warnings", []) for r in results)
    if not n:
        return []
    return [f"{n} of {len(results)} runs resumed as plant.model = 'ideal': their "
            "scenario.toml predates the [plant] table"]
