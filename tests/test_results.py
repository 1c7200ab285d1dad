"""results/ as data: provenance, the atomic write, resume, and every part's parser on a
small real output of the real command line."""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from vision_transport.reference import results as rs
from vision_transport.reference import results_tables as rt

TINY = ("--duration", "1", "--set", "camera.width_px=160", "--set", "camera.height_px=120")
CONTRACT = {"part", "title", "provenance", "tables", "notes", "data"}
PROVENANCE = {"command": str, "commit": str, "dirty": bool, "date": str, "machine": str,
              "python": str, "wall_time_s": float}


# -- provenance, atomic write, git ---------------------------------------------------------

def test_provenance_fields():
    p = rs.provenance(["vision-transport a", "vision-transport b"], "abc1234", True, 12.345)
    assert set(p) == set(PROVENANCE)
    assert all(isinstance(p[k], t) for k, t in PROVENANCE.items())
    assert p["command"] == "vision-transport a && vision-transport b"
    assert re.fullmatch(r"\d{4}-\d{2}-\d{2}", p["date"])
    assert f"{os.cpu_count()} cores" in p["machine"] and "GiB" in p["machine"]
    assert p["python"] == platform.python_version() and p["wall_time_s"] == 12.3


def test_head_commit_is_gits():
    sha = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=rs.REPO,
                         capture_output=True, text=True, check=True).stdout.strip()
    assert rs.head_commit() == sha


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path):
    path = tmp_path / "part.json"
    mask = os.umask(0o022)
    try:
        rs.write_json_atomic(path, {"a": 1, "nan": math.nan})
    finally:
        os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o644
    before = path.read_text()
    assert json.loads(before, parse_constant=lambda c: pytest.fail(c)) == {"a": 1, "nan": None}
    with pytest.raises(TypeError):
        rs.write_json_atomic(path, {"a": {1, 2}})  # a set: not JSON
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["part.json"]  # no temp file left


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args],
                          cwd=repo, capture_output=True, text=True, check=True).stdout.strip()


def _commit(repo: Path, rel: str, text: str) -> str:
    (repo / rel).parent.mkdir(parents=True, exist_ok=True)
    (repo / rel).write_text(text)
    _git(repo, "add", rel)
    _git(repo, "commit", "-q", "-m", rel)
    return _git(repo, "rev-parse", "--short", "HEAD")


def test_same_code_and_dirty_follow_vision_transport(tmp_path, monkeypatch):
    _git(tmp_path, "init", "-q")
    monkeypatch.setattr(rs, "REPO", tmp_path)
    a = _commit(tmp_path, "vision_transport/x.py", "x = 1\n")
    b = _commit(tmp_path, "results/controller.json", "{}\n")
    b2 = _commit(tmp_path, "vision_transport/reference/results.py", "# the generator\n")
    c = _commit(tmp_path, "vision_transport/x.py", "x = 2\n")
    assert rs.head_commit() == c
    assert rs.same_code(a, b) and rs.same_code(a, b2)  # results and reference/: not measured
    assert not rs.same_code(b2, c) and not rs.same_code("0000000", c)
    assert not rs.tree_dirty()
    (tmp_path / "docs.md").write_text("not code")
    assert not rs.tree_dirty()
    (tmp_path / "vision_transport" / "new.py").write_text("")
    assert rs.tree_dirty()
    (tmp_path / "vision_transport" / "new.py").unlink()
    (tmp_path / "vision_transport" / "x.py").write_text("x = 3\n")
    assert rs.tree_dirty()


def test_stale_reason(tmp_path):
    path, head = tmp_path / "p.json", rs.head_commit()
    assert rs.stale_reason(path, head) == "missing"
    path.write_text("not json")
    assert rs.stale_reason(path, head) == "unreadable"
    rs.write_json_atomic(path, {"provenance": {"commit": head}})
    assert rs.stale_reason(path, head) is None
    rs.write_json_atomic(path, {"provenance": {"commit": "0000000"}})
    assert "0000000" in rs.stale_reason(path, head)


# -- resume --------------------------------------------------------------------------------

class FakeCLI:
    """Stands in for the subprocess: records the commands, writes their outputs."""

    def __init__(self, fail_on: str | None = None):
        self.calls: list[list[str]] = []
        self.fail_on = fail_on

    def __call__(self, argv: list[str], stdout: bool) -> str:
        self.calls.append(argv)
        if self.fail_on and self.fail_on in argv:
            self.fail_on = None
            raise KeyboardInterrupt
        if stdout:
            return json.dumps({"x": len(self.calls)})
        out = Path(argv[argv.index("--out") + 1])
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.json").write_text('{"y": 2}')
        return ""


def _probe_build(work: Path) -> dict:
    x = rt.load_json(work / "a.json")["x"]
    return {"tables": [rt.make_table("t", "c", ["x"], [[x]])], "data": {"x": x}}


PROBE = rs.Part("probe", "Probe", 0.5, (
    rs.Step("a", ("bench", "x", "--json"), stdout=True),
    rs.Step("b", ("faults", "--out", "{out}", "--resume"))), _probe_build, timing=True)


@pytest.fixture
def probe(tmp_path, monkeypatch):
    fake = FakeCLI()
    monkeypatch.setitem(rs.PARTS, "probe", PROBE)
    monkeypatch.setattr(rs, "_subprocess", fake)
    args = ["--part", "probe", "--results-dir", str(tmp_path / "results"),
            "--work-dir", str(tmp_path / "work")]
    return fake, args, tmp_path / "results" / "probe.json"


def test_a_part_writes_the_contract(probe, tmp_path):
    fake, args, path = probe
    assert rs.main(args + ["--note", "Shared cores."]) == 0
    doc = json.loads(path.read_text())
    assert set(doc) == CONTRACT and doc["part"] == "probe"
    prov = doc["provenance"]
    assert set(prov) == set(PROVENANCE) and prov["commit"] == rs.head_commit()
    work = tmp_path / "work" / "probe"
    assert prov["command"] == ("vision-transport bench x --json && vision-transport faults "
                               f"--out {work / 'b'} --resume")
    assert doc["tables"] == [{"name": "t", "caption": "c", "columns": ["x"], "rows": [[1]]}]
    assert doc["notes"].startswith("Shared cores.") and "load averages" in doc["notes"]
    assert len(fake.calls) == 2


def test_resume_skips_current_redoes_other_commit_and_force(probe, tmp_path):
    fake, args, path = probe
    assert rs.main(args) == 0 and len(fake.calls) == 2
    stamp = path.stat().st_mtime_ns
    assert rs.main(args) == 0 and len(fake.calls) == 2  # made at this commit: skipped
    assert path.stat().st_mtime_ns == stamp
    doc = json.loads(path.read_text())
    doc["provenance"]["commit"] = "0000000"
    rs.write_json_atomic(path, doc)
    assert rs.main(args) == 0  # remade; the work folder is this code's, so no command reruns
    assert json.loads(path.read_text())["provenance"]["commit"] == rs.head_commit()
    assert len(fake.calls) == 2
    work_json = tmp_path / "work" / "probe" / "work.json"
    state = json.loads(work_json.read_text())
    rs.write_json_atomic(work_json, {**state, "commit": "0000000"})
    path.unlink()
    assert rs.main(args) == 0 and len(fake.calls) == 4  # work made by other code: redone
    assert rs.main(args + ["--force"]) == 0 and len(fake.calls) == 6
    assert json.loads(path.read_text())["data"] == {"x": 5}


def test_an_interrupted_part_continues(probe, monkeypatch):
    fake, args, path = probe
    fake.fail_on = "faults"
    assert rs.main(args) == 130 and not path.exists()
    assert rs.main(args) == 0
    assert [c[0] for c in fake.calls] == ["bench", "faults", "faults"]  # a not rerun


def test_list_prints_every_part_and_the_total(capsys):
    assert rs.main(["--list", "--results-dir", "/nonexistent"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == [*rs.PARTS, "total"]
    assert all("[missing]" in line for line in out[:-1])


# -- every part's parser on a small real output --------------------------------------------

def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "vision_transport", *args]


#: (part, key, command, stdout); "{out}" is the key's folder; copies: key -> other keys
TINY_RUNS = [
    ("table1", "table1-fast", ("bench", "table1", "--json", "--repeats", "2",
                               "--min-rounds", "1", "--budget", "0.01"), True),
    ("table1", "table1-jit", ("bench", "table1", "--json", "--repeats", "2", "--min-rounds",
                              "1", "--budget", "0.01", "--method", "jit"), True),
    ("sensing", "640x480-full", ("sensing-check", "--out", "{out}", "--poses", "4",
                                 "--width", "160", "--height", "120"), False),
    ("sensing", "640x480-window", ("sensing-check", "--out", "{out}", "--poses", "4",
                                   "--width", "160", "--height", "120", "--render-mode",
                                   "window"), False),
    ("loop", "paper-experiment", ("bench", "loop", "--json", "--duration", "0.5", "--set",
                                  "camera.width_px=160", "--set", "camera.height_px=120"), True),
    ("scenarios", "paper-experiment-seed0", ("run", "paper-experiment", "--out", "{out}",
                                             "--no-plots", *TINY), False),
    ("layouts", "paper-experiment", ("layouts", "paper-experiment", "--count", "1",
                                     "--sensing", "camera", "--no-progress", "--out",
                                     "{out}", *TINY), False),
    ("render", "paper-experiment", ("bench", "loop", "paper-experiment", "--compare",
                                    "--layouts", "1", "--families", "wall", "--out",
                                    "{out}", *TINY), False),
    ("families-dev-crossing", "paper-experiment", (
        "layouts", "paper-experiment", "--count", "1", "--sensing", "camera", "--family",
        "crossing", "--no-progress", "--out", "{out}", *TINY), False),
    ("faults", "paper-experiment", ("faults", "paper-experiment", "--seeds", "1",
                                    "--fault-seeds", "1", "--case", "latency", "--no-progress",
                                    "--out", "{out}", *TINY), False),
    ("speed", "speed", ("bench", "baseline", "HEAD", "--scenarios", "paper-experiment",
                        "--rounds", "1", "--duration", "0.5", "--controller-rounds", "1",
                        "--controller-repeats", "20", "--json"), True),
    ("tune", "grid", ("sweep", "paper-experiment", "--delta-c", "0.4", "--k-c", "1,3",
                      "--seeds", "1", "--no-progress", "--out", "{out}", *TINY), False),
]
COPIES = {("sensing", "640x480-full"): ["320x240-full"],
          ("loop", "paper-experiment.json"): ["paper-sim-30s.json"],
          ("scenarios", "paper-experiment-seed0"): ["paper-experiment-seed1", "paper-sim-seed0"],
          ("layouts", "paper-experiment"): ["paper-sim"],
          ("families-dev-crossing", "paper-experiment"): ["paper-sim"],
          ("render", "paper-experiment"): ["paper-sim"],
          ("faults", "paper-experiment"): ["paper-sim"], ("tune", "grid"): ["fresh-seeds"]}


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """A work folder per part with small real outputs under the parts' keys; the
    controller part run whole through :func:`run_part` and the real subprocess."""
    root = tmp_path_factory.mktemp("work")
    procs = []
    with contextlib.ExitStack() as stack:
        for part, key, args, stdout in TINY_RUNS:
            (root / part).mkdir(exist_ok=True)
            out = root / part / key
            argv = _cli(*[str(out) if a == "{out}" else a for a in args])
            sink = (stack.enter_context(out.with_name(f"{key}.json").open("w")) if stdout
                    else subprocess.DEVNULL)
            procs.append((subprocess.Popen(argv, stdout=sink, stderr=subprocess.PIPE), argv))
        part = rs.Part("controller", "Controller", 1, (rs.Step(
            "controller", ("bench", "controller", "--json", "--repeats", "3"), stdout=True),),
            rt.build_controller, timing=True)
        doc = rs.run_part(part, root / "results", root, note="Shared.")
        for proc, argv in procs:
            _, err = proc.communicate()
            assert proc.returncode == 0, f"{argv}: {err.decode()[-2000:]}"
    for (part, key), others in COPIES.items():
        for other in others:
            copy = shutil.copytree if (root / part / key).is_dir() else shutil.copyfile
            copy(root / part / key, root / part / other)
    return root, doc


def _check_tables(tables: list[dict]) -> None:
    for t in tables:
        assert set(t) == {"name", "caption", "columns", "rows"} and t["rows"]
        for row in t["rows"]:
            assert len(row) == len(t["columns"])
            assert all(isinstance(c, (str, int, float)) and c == c for c in row), row
    json.dumps(tables, allow_nan=False)


def _build(work, name: str) -> dict:
    root, _ = work
    built = rs.PARTS[name].build(root / name)
    _check_tables(built["tables"])
    json.dumps(rs._clean(built["data"]), allow_nan=False)
    return built


def test_controller_part_through_the_real_cli(work):
    root, doc = work
    raw = json.loads((root / "controller" / "controller.json").read_text())
    assert raw["repeats"] == 3 and doc["data"] == raw
    assert doc["provenance"]["command"] == "vision-transport bench controller --json --repeats 3"
    assert json.loads((root / "results" / "controller.json").read_text()) == doc
    (table,) = doc["tables"]
    _check_tables(doc["tables"])
    assert table["rows"][0][1] == round(raw["leader_step_us"]["median"], 1)
    ok = raw["meets_targets"]["follower_step_median_us"]
    assert table["rows"][1][3].endswith(": met" if ok else ": not met")
    if raw.get("leader_step_jit_us"):  # the extra 'fast': the compiled leader's row last
        assert table["rows"][-1][:2] == ["leader step, compiled (leader.method 'jit')",
                                         round(raw["leader_step_jit_us"]["median"], 1)]
    assert table["rows"][4][1].count(" / ") == 2
    assert doc["notes"].startswith("Shared.")


def test_table1_parser(work):
    built = _build(work, "table1")
    names = [t["name"] for t in built["tables"]]
    assert names == [f"{k}-{m}" for m in ("fast", "jit") for k in ("side-by-side", "scaling",
                                                                   "status")]
    raw = built["data"]["fast"]
    side = built["tables"][0]["rows"]
    assert side[-1][0] == "Ours"
    assert side[-1][7] == round(raw["settings"]["paper"]["methods"]["ours"]["median"] / 1000, 4)
    assert len(built["tables"][1]["rows"]) == len(raw["settings"]) == 7
    assert "'jit'" in built["notes"] and "target ≥ 100x" in built["notes"]


def test_sensing_parser(work):
    built = _build(work, "sensing")
    (table,) = built["tables"]
    assert table["columns"] == ["figure", "640x480 full", "640x480 window", "320x240 full"]
    full, window = built["data"]["640x480-full"], built["data"]["640x480-window"]
    assert table["rows"][1][1:3] == [f"{100 * full['detection_rate']:.1f} %",
                                     f"{100 * window['detection_rate']:.1f} %"]
    assert table["rows"][8][1] == "-" and table["rows"][8][2].startswith(str(window["windows"]))


def test_loop_parser(work):
    built = _build(work, "loop")
    (table,) = built["tables"]
    assert len(table["columns"]) == 7 and len(table["rows"]) == 13
    raw = built["data"]["paper-experiment"]["modes"]
    rtf = [r for r in table["rows"] if r[0] == "real-time factor"][0]
    assert rtf[1:3] == [round(raw["full"]["real_time_factor"], 2),
                        round(raw["window"]["real_time_factor"], 2)]


def test_scenarios_parser(work):
    root, _ = work
    built = _build(work, "scenarios")
    (table,) = built["tables"]
    assert len(table["rows"]) == 3 and table["rows"][0][:3] == ["paper-experiment", 0, "no"]
    run = root / "scenarios" / "paper-experiment-seed0"
    summary = json.loads((run / "summary.json").read_text())
    with (run / "camera.csv").open() as f:
        err = [math.hypot(float(r["est_x_m"]) - float(r["true_x_m"]),
                          float(r["est_y_m"]) - float(r["true_y_m"]))
               for r in csv.DictReader(f) if r["detected"] == "1"]
    row = table["rows"][0]
    assert row[3] == "not reached" and row[4] == f"{100 * summary['tag_loss_rate']:.1f} %"
    assert row[7] == round(100 * math.sqrt(sum(e * e for e in err) / len(err)), 1)
    assert row[11] == round(summary["wall_time_s"])


def test_layouts_parser(work):
    built = _build(work, "layouts")
    rows, failures = (t["rows"] for t in built["tables"])
    assert len(rows) == 2 and {r[1] for r in rows} == {"diff_drive"}
    assert rows[0][2] == "1 (1 x 1)" and rows[0][3].startswith("0 % [0, ")
    assert len(failures) == 2 and failures[0][4] == "leader_stuck_or_timeout"
    ideal = rs.PARTS["layouts-ideal"].build(work[0] / "layouts")
    assert {r[1] for r in ideal["tables"][0]["rows"]} == {"ideal"}
    assert "plant.model = 'ideal'" in ideal["tables"][0]["caption"]


def test_family_parser(work):
    built = _build(work, "families-dev-crossing")
    rows, failures = (t["rows"] for t in built["tables"])
    assert [r[0] for r in rows] == ["paper-experiment", "paper-sim"]
    assert rows[0][1] == "diff_drive" and rows[0][2] == "1 (1 x 1)"
    assert "The crossing family, dev layouts" in built["tables"][0]["caption"]
    assert len(failures) == 2  # a tiny run reaches no goal
    steps = rs.PARTS["families-dev-crowd"].steps
    assert [s.key for s in steps] == ["paper-experiment-mixed", "paper-experiment-wall",
                                      "paper-sim-mixed", "paper-sim-wall"]
    test = rs.PARTS["families-test-wall"].steps[0].args
    assert test[test.index("--split"):test.index("--split") + 2] == ("--split", "test")
    assert "webcam" in test


def test_render_parser(work):
    built = _build(work, "render")
    agreement, pairs = (t["rows"] for t in built["tables"])
    assert [r[0] for r in agreement] == ["paper-experiment", "paper-sim"]
    assert agreement[0][1] == "1 of 1"
    assert pairs[0][:3] == ["paper-experiment", "wall", 0]


def test_faults_parser(work):
    built = _build(work, "faults")
    rows, failures = (t["rows"] for t in built["tables"])
    assert [r[1] for r in rows] == ["preset:harsh", "latency"] * 2
    assert rows[0][2] == "1 (seed 0)" and rows[0][3].startswith("0/1 [0, ") and rows[0][4] == "0"
    assert len(failures) == 4


def test_tune_parser(work):
    built = _build(work, "tune")
    grid, fresh = built["tables"]
    assert [r[:2] for r in grid["rows"]] == [[0.4, 1.0], [0.4, 3.0]]
    assert grid["rows"][0][5] == "0 of 1"
    assert [r[2] for r in fresh["rows"]] == ["the paper's", ""]  # paper-experiment's gains
    assert built["notes"] == "Best feasible point of the grid: none."


def test_speed_controller_parser(work):
    """The controller rounds alone have their own part, built by the speed part's builder
    from its own step's output."""
    root, _ = work
    (root / "speed-controller").mkdir(exist_ok=True)
    shutil.copyfile(root / "speed" / "speed.json",
                    root / "speed-controller" / "speed-controller.json")
    built = _build(work, "speed-controller")
    assert "speed-controller" in [t["name"] for t in built["tables"]]
    assert rs.PARTS["speed-controller"].steps[0].args[:6] == (
        "bench", "baseline", rt.SPEED_BASELINE, "--rounds", "0", "--controller-rounds")


def test_speed_parser(work):
    built = _build(work, "speed")
    table, ctl = built["tables"]  # no tune table without --tune-trials
    assert table["name"] == "speed-paper-experiment"
    assert table["rows"][0][0] == "real-time factor" and " / " in table["rows"][0][1]
    assert float(table["rows"][1][1]) > 0
    assert ctl["name"] == "speed-controller" and len(ctl["rows"][0]) == 2
    assert float(ctl["rows"][1][1]) > 0 and float(ctl["rows"][5][1]) > 0
    assert rs.PARTS["speed"].steps[0].args[:3] == ("bench", "baseline", rt.SPEED_BASELINE)
