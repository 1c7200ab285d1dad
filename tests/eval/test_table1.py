"""``bench table1``: the result's keys and the printed table's shape (small repeats;
timings are not checked)."""

from __future__ import annotations

import json

import pytest

from vision_transport.cli import main
from vision_transport.eval.benchmarks.table1 import (
    CONSTRAINT_COUNTS,
    FOLLOWER_COUNTS,
    METHODS,
    PAPER_TABLE_I,
    bench_table1,
    format_table1,
    grid_followers,
)


def test_grid_followers_are_behind_the_leader_and_apart():
    fs = grid_followers(10)
    assert len(fs) == 10 and all(f.s_m >= 1.0 for f in fs)
    pos = {(f.s_m, f.q_m) for f in fs}
    assert len(pos) == 10


def test_paper_setting_only():
    r = bench_table1(repeats=2, min_rounds=2, budget_s=0.0, scaling=False)
    assert set(r["settings"]) == {"paper"}
    st = r["settings"]["paper"]
    assert st["followers"] == 3 and st["rounds"] == 2
    for m in METHODS:
        s = st["methods"][m]
        for key in ("median", "iqr", "mean", "std", "n", "ratio"):
            assert key in s
    assert st["methods"]["ours"]["n"] == 2 * 3  # every follower, every round
    # and alone on the same states, as many steps
    assert st["methods"]["ours"]["alone"]["n"] == 2 * 3
    assert st["methods"]["ours"]["alone"]["median"] > 0
    assert st["methods"]["hqp_central"]["n"] == 2  # the team, every round
    assert sum(st["methods"]["cbf_qp"]["status"].values()) == 6
    assert st["methods"]["cbf_qp_central"]["variables"] == 6
    lines = format_table1(r)
    for name in PAPER_TABLE_I:
        assert any(line.startswith(name) for line in lines)
    assert any("target >= 100x" in line for line in lines)
    assert sum(1 for line in lines if line.startswith("paper ")) == 2
    assert any(line.startswith("Ours, alone") for line in lines)


def test_scaling_rows_and_the_cli_json(capsys):
    assert main(["bench", "table1", "--json", "--repeats", "1", "--min-rounds", "1",
                 "--budget", "0.001"]) == 0
    r = json.loads(capsys.readouterr().out)
    names = [f"followers {n}" for n in FOLLOWER_COUNTS] + [
        f"constraints +{n}" for n in CONSTRAINT_COUNTS]
    assert list(r["settings"]) == ["paper", *names]
    assert r["settings"]["followers 30"]["methods"]["cbf_qp_central"]["variables"] == 60
    assert r["settings"]["constraints +1000"]["constraints_added"] == 1000
    terms = [r["settings"][f"constraints +{n}"]["terms_per_follower"]
             for n in CONSTRAINT_COUNTS]
    assert terms == sorted(terms)


def test_the_compiled_form_times_every_method_with_it(capsys):
    r = bench_table1(repeats=2, min_rounds=2, budget_s=0.0, scaling=False, method="jit")
    assert r["method"] == "jit"
    assert r["settings"]["paper"]["methods"]["hqp"]["n"] == 6
    assert "method 'jit'" in format_table1(r)[0]
    with pytest.raises(SystemExit) as exit_:
        main(["bench", "table1", "--no-scaling", "--method", "numba"])
    assert exit_.value.code == 2 and "invalid choice" in capsys.readouterr().err

