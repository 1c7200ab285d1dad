"""Bad input is found by the loader, before anything runs: scalable-constraint expressions
outside the safe grammar, and numbers out of their (finite) ranges; the CLI reports
either in one line with exit status 2."""

from __future__ import annotations

import pytest

from vision_transport.cli import main
from vision_transport.config import load_scenario
from vision_transport.errors import ConfigError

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
