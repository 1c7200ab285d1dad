"""Bad input is found by the loader, before anything runs: scalable-constraint expressions
outside the safe grammar, and numbers out of their (finite) ranges; the CLI reports
either in one line with exit status 2."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import tempfile
import typing
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vision_transport.cli import main
from vision_transport.config import (
    Scenario,
    _tuple_item_type,
    apply_overrides,
    builtin_names,
    dump_toml,
    from_dict,
    load_scenario,
    read_scenario_data,
    to_dict,
)
from vision_transport.config.presets import preset_names, preset_overrides
from vision_transport.errors import ConfigError

#: The keys whose documentation gives +-inf a meaning (accepted besides the finite range).
INF_KEYS = {"constraints[].lower", "constraints[].upper", "camera.search_after_s",
            "camera.search_sigmas", "people[].patience_s"}
#: A small camera and a short run, as the property test runs every scenario it loads.
SMALL = ["camera.width_px=160", "camera.height_px=120", "scenario.duration_s=0.5"]

BAD_EXPRESSIONS = {
    "syntax": ("dist <= (3", "syntax error"),
    "unknown_name": ("speed * dist <= 3", "unknown name 'speed'"),
    "forbidden_call": ("__import__('os').system('true') <= 3", "only calls of"),
    "unknown_function": ("exp(dist) <= 3", "unknown function 'exp'"),
    "attribute": ("dist.real <= 3", "attribute access"),
    "too_long": ("dist + " * 400 + "dist <= 3", "longer than"),
    "huge_number": ("dist + " + "9" * 400 + " <= 3", "out of range"),
    "string": ("'a' <= dist", "only numbers"),
    "no_bound": ("dist", "no finite bound"),
    "nan_bound": ("dist <= 1e308 * 10 - 1e308 * 10", "NaN"),
}


def _constraint_file(tmp_path, expr: str):
    path = tmp_path / "bad-expr.toml"
    text = expr.replace("\\", "\\\\").replace('"', '\\"')
    path.write_text(f'[[followers]]\ns_m = 1.0\n\n[[constraints]]\nname = "c0"\n'
                    f'expr = "0.1 <= dist"\n\n[[constraints]]\nname = "c1"\nexpr = "{text}"\n')
    return path


@pytest.mark.parametrize("kind", sorted(BAD_EXPRESSIONS))
def test_bad_expression_is_a_config_error_of_the_loader(tmp_path, kind):
    expr, fragment = BAD_EXPRESSIONS[kind]
    path = _constraint_file(tmp_path, expr)
    with pytest.raises(ConfigError) as info:
        load_scenario(str(path))
    assert info.value.key == "constraints[1].expr"
    assert info.value.source == str(path)
    assert fragment in info.value.problem


@pytest.mark.parametrize("kind", sorted(BAD_EXPRESSIONS))
def test_bad_expression_exits_2_in_one_line(tmp_path, capsys, kind):
    expr, fragment = BAD_EXPRESSIONS[kind]
    path = _constraint_file(tmp_path, expr)
    out = tmp_path / "run"
    code = main(["run", str(path), "--out", str(out), "--no-plots"])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert str(path) in lines[0] and "constraints[1].expr" in lines[0] and fragment in lines[0]
    assert "Traceback" not in err
    assert not out.exists()                                 # nothing ran, nothing written


# ---------------------------------------------------------------------------------------
# Every number has a finite range


def _numeric_fields(cls: type = Scenario, prefix: str = ""):
    """(dotted key, type, metadata) of every int/float field, ``[]`` for array items."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        item = _tuple_item_type(tp)
        if dataclasses.is_dataclass(tp):
            yield from _numeric_fields(tp, f"{prefix}{f.name}.")
        elif item is not None and dataclasses.is_dataclass(item):
            yield from _numeric_fields(item, f"{prefix}{f.name}[].")
        elif tp in (int, float) or item is float:
            yield f"{prefix}{f.name}", tp, dict(f.metadata)


def test_every_numeric_key_has_a_finite_range():
    fields = list(_numeric_fields())
    assert len(fields) > 100
    for key, _, meta in fields:
        lo, hi = meta.get("lo"), meta.get("hi")
        assert lo is not None and hi is not None, key
        assert math.isfinite(lo) and math.isfinite(hi) and lo < hi, key
        assert bool(meta.get("allow_inf")) == (key in INF_KEYS), key


def test_builtins_and_presets_are_inside_the_ranges():
    for name in builtin_names():
        sc = load_scenario(name)
        assert load_scenario(name, SMALL).camera.width_px == 160
        for preset in preset_names():
            load_scenario(name, preset_overrides(preset))
        # the resolved scenario (infinite constraint bounds included) loads again
        path = Path(tempfile.mkdtemp()) / "resolved.toml"
        path.write_text(dump_toml(sc), encoding="utf-8")
        assert load_scenario(str(path)) == sc


@pytest.mark.parametrize("text", ["inf", "-inf", "nan", "1e300", "-1e300"])
def test_non_finite_and_huge_numbers_are_refused(text):
    with pytest.raises(ConfigError) as info:
        load_scenario("paper-experiment", [f"formation.cable_length_m={text}"])
    assert info.value.key == "formation.cable_length_m"


def test_huge_integers_are_refused_in_one_short_line():
    for text in ("1e300", str(2**70), "-1e300"):
        with pytest.raises(ConfigError) as info:
            load_scenario("paper-experiment", [f"lidar.beams={text}"])
        assert info.value.key == "lidar.beams" and len(str(info.value)) < 200


def test_infinity_only_where_documented():
    sc = load_scenario("paper-sim", ["camera.search_after_s=inf", "constraints.0.lower=-inf"])
    assert sc.camera.search_after_s == math.inf and sc.constraints[0].lower == -math.inf
    with pytest.raises(ConfigError, match="constraints.0..gamma"):
        load_scenario("paper-sim", ["constraints.0.gamma=inf"])
    with pytest.raises(ConfigError, match="NaN"):
        load_scenario("paper-sim", ["constraints.0.upper=nan"])


def _scenario_keys(name: str = "paper-experiment") -> list[tuple[str, dict]]:
    """(override key, metadata) of every numeric value of the resolved built-in scenario,
    array items as ``followers.0.s_m``."""
    metas = {key: meta for key, _, meta in _numeric_fields()}
    out = []

    def walk(value, parts, generic):
        if isinstance(value, dict):
            for k, v in value.items():
                walk(v, [*parts, k], [*generic, k])
        elif isinstance(value, list) and value and all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in value):
            # an array of numbers (camera.distortion) is set whole: its first item varies
            out.append((".".join(parts), {**metas[".".join(generic)], "array": len(value)}))
        elif isinstance(value, list):
            for n, v in enumerate(value):
                walk(v, [*parts, str(n)], [*generic[:-1], generic[-1] + "[]"])
        elif isinstance(value, int | float) and not isinstance(value, bool):
            out.append((".".join(parts), metas[".".join(generic)]))

    walk(to_dict(load_scenario(name)), [], [])
    return out


KEYS = _scenario_keys()


def _literal(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


def _candidates(meta: dict) -> list[str]:
    """TOML values to try for one key: its bounds, just outside them, huge, tiny,
    negative, NaN and infinities."""
    lo, hi = meta["lo"], meta["hi"]
    values = [lo, hi, lo - 1e-6 * max(1.0, abs(lo)), hi + 1e-6 * max(1.0, abs(hi)),
              1e300, -1e300, 1e-300, -1.0, math.nan, math.inf, -math.inf]
    if meta.get("array"):
        rest = ", 0.0" * (meta["array"] - 1)
        return [f"[{_literal(v)}{rest}]" for v in values]
    return [_literal(v) for v in values]


def test_keys_cover_the_scenario():
    keys = {k for k, _ in KEYS}
    assert {"formation.cable_length_m", "followers.1.q_m", "obstacles.0.x_m",
            "camera.near_m", "scenario.dt_s", "faults.comms_burst_mean"} <= keys


def test_every_key_and_bad_value_loads_or_is_a_config_error():
    """Cheap and exhaustive (no runs): any other exception from the loader is a bug."""
    data, source = read_scenario_data("paper-experiment")
    for key, meta in KEYS:
        for text in _candidates(meta):
            try:
                from_dict(apply_overrides(data, [*SMALL, f"{key}={text}"]), source)
            except ConfigError as exc:
                assert "\n" not in str(exc), (key, text)


def _run_briefly(sc: Scenario) -> dict:
    from vision_transport.studies.run import run_scenario

    meta = dataclasses.replace(sc.scenario, duration_s=min(sc.scenario.duration_s, 0.5))
    sc = dataclasses.replace(sc, scenario=meta)
    with tempfile.TemporaryDirectory() as tmp:
        summary, _ = run_scenario(sc, Path(tmp) / "run", plots=False, record_timing=False)
    return summary


@settings(max_examples=20, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(KEYS).flatmap(lambda km: st.tuples(st.just(km[0]), st.one_of(
    st.sampled_from([_literal(km[1]["lo"]), _literal(km[1]["hi"])]),   # half of them run
    st.sampled_from(_candidates(km[1]))))))
def test_a_loaded_scenario_runs(key_value):
    """Whatever one key is set to, the loader refuses it (ConfigError) or the scenario runs
    0.5 s of simulation and is summarised without an exception."""
    key, text = key_value
    try:
        sc = load_scenario("paper-experiment", [*SMALL, f"{key}={text}"])
    except ConfigError:
        return
    summary = _run_briefly(sc)
    assert summary["steps"] >= 1


@pytest.mark.parametrize("value", ["1e300", "nan", "inf", "-1"])
def test_cli_out_of_range_exits_2_in_one_line(tmp_path, capsys, value):
    out = tmp_path / "run"
    code = main(["run", "paper-experiment", "--set", f"formation.cable_length_m={value}",
                 "--out", str(out), "--no-plots"])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "paper-experiment" in lines[0] and "formation.cable_length_m" in lines[0]
    assert "Traceback" not in err
    assert not out.exists()


def test_module_entry_point_refuses_a_huge_cable_without_traceback(tmp_path):
    path = tmp_path / "huge.toml"
    path.write_text("[formation]\ncable_length_m = 1e300\n\n[[followers]]\ns_m = 1.0\n")
    proc = subprocess.run([sys.executable, "-m", "vision_transport", "run", str(path),
                           "--out", str(tmp_path / "run"), "--no-plots"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert str(path) in proc.stderr and "formation.cable_length_m" in proc.stderr
