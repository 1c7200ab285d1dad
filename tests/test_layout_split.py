"""The dev/test split of the generated layouts (``layout.split``, ``--split``): dev
layout L is the layout L of before the split existed, test layout L is drawn from seed
L + 2^31 by the same rules, and the split reaches the run, the generated scenario file
and the layout study."""

from __future__ import annotations

import hashlib
import json

import pytest

from vision_transport.cli import main
from vision_transport.config import load_scenario
from vision_transport.config.layout import TEST_SEED_OFFSET, generate_layout
from vision_transport.errors import ConfigError
from vision_transport.studies.layouts import run_layouts

#: sha256 of the goals and obstacles of layouts 0-4, recorded before the split existed.
DEV_LAYOUTS = {
    "paper-experiment": "aeed69265f7c70ed862b121011dd9dd49db1de32bd714b19748fb5bf7826cacb",
    "paper-sim": "b5a8e0bc29820da572f999a22c9a4ac6cb26ee7c3f803c5df72562d4c397c23b",
}


def _digest(robots: str, split: str) -> str:
    h = hashlib.sha256()
    for seed in range(5):
        sc = load_scenario(robots, ["layout.kind=random", f"layout.seed={seed}",
                                    f"layout.split={split}"])
        h.update(repr((sc.goal.x_m, sc.goal.y_m, sc.obstacles)).encode())
    return h.hexdigest()


@pytest.mark.parametrize("robots", sorted(DEV_LAYOUTS))
def test_dev_layouts_are_the_layouts_of_before_and_test_ones_differ(robots):
    assert _digest(robots, "dev") == DEV_LAYOUTS[robots]
    assert _digest(robots, "test") != DEV_LAYOUTS[robots]


def test_test_layout_l_is_drawn_from_seed_l_plus_2_to_the_31():
    test = load_scenario("paper-experiment", ["layout.seed=3", "layout.split=test"])
    # the seed itself is not a dev seed: dev seeds stop below the offset
    with pytest.raises(ConfigError, match="layout.seed"):
        load_scenario("paper-experiment", [f"layout.seed={TEST_SEED_OFFSET + 3}"])
    lay = generate_layout(test)
    assert lay.split == "test" and lay.seed == 3
    resolved = load_scenario("paper-experiment", ["layout.kind=random", "layout.seed=3",
                                                  "layout.split=test"])
    assert resolved.scenario.name == "paper-experiment-test-layout3"
    assert "layout 3 (test)" in resolved.scenario.description
    assert resolved.obstacles == lay.obstacles


def test_generate_writes_the_split(tmp_path, capsys):
    out = tmp_path / "t.toml"
    assert main(["scenarios", "--generate", "paper-experiment", "--layout-seed", "2",
                 "--split", "test", "--out", str(out)]) == 0
    text = out.read_text()
    assert "--layout-seed 2 --split test" in text.splitlines()[0]
    assert load_scenario(str(out)).scenario.name == "paper-experiment-test-layout2"
    # --split without --generate is refused in one line
    assert main(["scenarios", "--split", "test"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_the_layout_study_records_its_split(tmp_path):
    fast = ["plant.model=ideal", "camera.width_px=160", "camera.height_px=120",
            "scenario.duration_s=0.5", "layout.goal_distance_min_m=5",
            "layout.goal_distance_max_m=6", "layout.obstacles_min=1",
            "layout.obstacles_max=2", "layout.clear_start_m=1.5", "layout.clear_goal_m=0.5",
            "layout.split=test"]
    result = run_layouts("paper-experiment", tmp_path / "s", count=1, seeds=1,
                         sensing=["ideal"], overrides=fast)
    assert result.split == "test"
    summary = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert summary["split"] == "test"
    assert 'split = "test"' in (tmp_path / "s" / "study.toml").read_text()
