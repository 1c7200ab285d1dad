"""Bad input on the command line: exit status 2, one line naming file and key, nothing written."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from vision_transport.cli import main


def _run(capsys, argv):
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_scenarios_lists_builtins(capsys):
    code, out, _ = _run(capsys, ["scenarios"])
    assert code == 0
    names = [line.split()[0] for line in out.splitlines()]
    assert {"paper-sim", "paper-experiment", "open-field"} <= set(names)


@pytest.mark.parametrize(
    ("setup", "argv_tail", "fragments"),
    [
        (None, ["paper-sin"], ["paper-sin", "unknown scenario", "paper-sim"]),
        (None, ["paper-sim", "--set", "camera.delta_c=0.3"],
         ["camera.delta_c", "did you mean 'delta_c_rad'"]),
        (None, ["paper-sim", "--set", "camera.rate_hz=-5"], ["camera.rate_hz", "must be > 0"]),
        (None, ["paper-sim", "--set", "camera.width_px='big'"],
         ["camera.width_px", "expected an integer"]),
        ("unknown", ["{path}"], ["{path}", "leader.v_tilde", "did you mean 'v_tilde_mps'"]),
        ("malformed", ["{path}"], ["{path}", "malformed TOML"]),
        ("missing", ["{path}"], ["{path}", "cannot read file"]),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, setup, argv_tail, fragments):
    path = tmp_path / "scenario.toml"
    if setup == "unknown":
        path.write_text("[leader]\nv_tilde = 0.3\n[[followers]]\ns_m = 1.0\n")
    elif setup == "malformed":
        path.write_text("[leader\nv_tilde_mps = 0.3\n")
    out_dir = tmp_path / "run"
    argv = ["run", *[a.replace("{path}", str(path)) for a in argv_tail], "--out", str(out_dir)]
    code, out, err = _run(capsys, argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for fragment in fragments:
        assert fragment.replace("{path}", str(path)) in lines[0]
    assert "Traceback" not in err
    assert not (out_dir / "summary.json").exists()


def test_bad_cli_value_exits_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["run", "--frames", "-1"])
    assert info.value.code == 2
    assert "--frames" in capsys.readouterr().err


def test_module_entry_point_reports_without_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[camera]\nhfov_deg = 'wide'\n[[followers]]\n")
    proc = subprocess.run([sys.executable, "-m", "vision_transport", "run", str(bad)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1
    assert "camera.hfov_deg" in proc.stderr and str(bad) in proc.stderr
    assert "Traceback" not in proc.stderr


def test_broken_paper_condition_is_a_warning_not_silence(tmp_path, capsys):
    out = tmp_path / "warn"
    code = main(["run", "open-field", "--out", str(out), "--duration", "0.2", "--no-plots",
                 "--set", "leader.d_o_m=0.5", "--set", "camera.width_px=160",
                 "--set", "camera.height_px=120"])
    assert code == 0
    err = capsys.readouterr().err
    assert "warning" in err and "d_o = 0.5" in err
    summary = json.loads((out / "summary.json").read_text())
    assert any("d_o = 0.5" in w for w in summary["warnings"])


def test_jit_without_its_extra_is_exit_2_and_writes_nothing(capsys, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "numba", None)
    monkeypatch.delitem(sys.modules, "vision_transport.control._jit_kernels", raising=False)
    monkeypatch.delattr("vision_transport.control._jit_kernels", raising=False)
    out = tmp_path / "run"
    code, _, err = _run(capsys, ["run", "paper-experiment", "--duration", "0.2", "--set",
                                 "preservation.method=jit", "--out", str(out), "--no-plots"])
    assert code == 2 and not out.exists()
    assert err.count("\n") == 1 and "preservation.method" in err and "'fast'" in err
    code, _, err = _run(capsys, ["run", "paper-experiment", "--set",
                                 "preservation.method=numba", "--out", str(out)])
    assert code == 2 and "preservation.method" in err and "fast, reference, jit" in err
