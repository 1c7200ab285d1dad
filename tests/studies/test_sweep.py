"""`vision-transport sweep`: one run per gain pair, a table, and checked input."""

from __future__ import annotations

import json

import pytest

from vision_transport.cli import main


@pytest.mark.slow
def test_sweep_writes_a_table(tmp_path, capsys):
    out = tmp_path / "sweep"
    code = main(["sweep", "open-field", "--delta-c", "0.1,0.5", "--k-c", "1", "--duration",
                 "0.5", "--out", str(out), "--set", "camera.width_px=160",
                 "--set", "camera.height_px=120"])
    assert code == 0
    data = json.loads((out / "sweep.json").read_text())
    assert [(p["delta_c_rad"], p["k_c"]) for p in data["points"]] == [(0.1, 1.0), (0.5, 1.0)]
    lines = (out / "sweep.csv").read_text().splitlines()
    assert lines[0].startswith("delta_c_rad,k_c,tag_loss_rate")
    assert len(lines) == 3
    for p in data["points"]:
        assert 0.0 <= p["tag_loss_rate"] <= 1.0
        assert (tmp_path / "sweep" / p["run_dir"].split("/")[-1] / "summary.json").exists()
    assert "tag loss" in capsys.readouterr().out


def test_sweep_rejects_a_bad_gain_before_running(tmp_path, capsys):
    code = main(["sweep", "open-field", "--delta-c", "0.1", "--k-c", "-1", "--out",
                 str(tmp_path / "s")])
    assert code == 2
    err = capsys.readouterr().err
    assert "camera.k_c" in err and "must be >= 0" in err
    assert not (tmp_path / "s").exists()
