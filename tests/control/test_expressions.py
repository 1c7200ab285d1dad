"""The safe grammar of scalable constraints and its interval evaluation."""

import math

import numpy as np
import pytest

from vision_transport.control.constraint_set import (
    ExpressionError,
    expression_constraint,
    parse_expression,
)
from vision_transport.errors import VisionTransportError

VB = WB = 1.8


def test_paper_example_one():
    e = parse_expression("v_bar**2 + abs(omega)*dist <= 8")
    assert e.upper == 8.0 and e.lower == -math.inf
    lo, hi = e.interval(2.0, VB, WB)
    assert lo == pytest.approx(3.24) and hi == pytest.approx(3.24 + 1.8 * 2.0)
    # hi(dist) <= 8  <=>  ||p_j|| <= (8 - 3.24)/1.8 = 2.644
    d_max = (8 - 3.24) / 1.8
    assert d_max == pytest.approx(2.644, abs=1e-3)
    assert e.interval(d_max, VB, WB)[1] == pytest.approx(8.0)
    assert e.evaluate(0.3, -0.5, 2.0, VB, WB) == pytest.approx(3.24 + 0.5 * 2.0)


def test_paper_example_two():
    e = parse_expression("omega_bar + dist**2 <= 8")
    d_max = math.sqrt(8 - 1.8)
    assert d_max == pytest.approx(2.490, abs=1e-3)
    lo, hi = e.interval(np.array([1.0, d_max]), VB, WB)
    assert hi == pytest.approx([2.8, 8.0])
    assert lo == pytest.approx(hi)


def test_interval_arithmetic_general():
    e = parse_expression("v*omega - dist")
    lo, hi = e.interval(1.0, 2.0, 3.0)
    assert (lo, hi) == pytest.approx((-7.0, 5.0))
    e = parse_expression("v**2 + min(dist, 1) + max(abs(omega), 0.5) / 2")
    lo, hi = e.interval(3.0, 2.0, 0.2)
    assert (lo, hi) == pytest.approx((0 + 1 + 0.25, 4 + 1 + 0.25))
    e = parse_expression("sqrt(dist) * -v")
    lo, hi = e.interval(4.0, 1.0, 1.0)
    assert (lo, hi) == pytest.approx((-2.0, 2.0))
    e = parse_expression("1 / (v + 2)")  # v in [-1, 1]: 1/[1, 3]
    assert e.interval(0.0, 1.0, 1.0) == pytest.approx((1 / 3, 1.0))
    e = parse_expression("1 / v")  # contains 0
    lo, hi = e.interval(0.0, 1.0, 1.0)
    assert lo == -math.inf and hi == math.inf


def test_interval_encloses_samples():
    rng = np.random.default_rng(0)
    exprs = ["v**2 + v*omega + dist", "abs(v - omega)*dist**2", "min(v, omega) - max(v, dist)",
             "(v + 1)**3 / (dist + 1)", "sqrt(abs(omega)) + v_bar*omega_bar"]
    for text in exprs:
        e = parse_expression(text)
        for d in (0.5, 1.0, 2.5):
            lo, hi = e.interval(d, 1.2, 0.7)
            v = rng.uniform(-1.2, 1.2, 500)
            w = rng.uniform(-0.7, 0.7, 500)
            vals = e.evaluate(v, w, d, 1.2, 0.7)
            assert np.all(vals >= lo - 1e-12) and np.all(vals <= hi + 1e-12), text


def test_two_sided_comparison():
    e = parse_expression("1 <= dist + abs(v) <= 3")
    assert (e.lower, e.upper) == (1.0, 3.0)
    e = parse_expression("8 >= dist")
    assert e.upper == 8.0
    c = expression_constraint("dist >= 0.5", upper=4.0, gamma=0.2)
    assert (c.lower, c.upper) == (0.5, 4.0)


@pytest.mark.parametrize("text", [
    "__import__('os').system('true')",
    "dist.real",
    "(1).__class__",
    "foo + dist",
    "open('x')",
    "dist if v else omega",
    "[dist][0]",
    "lambda: 1",
    "dist ** v",
    "dist % 2",
    "dist == 1",
    "abs(dist, v)",
    "min(dist)",
    "abs(x=dist)",
    "'a' + dist",
    "True + dist",
    "dist <=",
    "v <= dist <= 3",
])
def test_rejections(text):
    with pytest.raises(ExpressionError):
        parse_expression(text)


def test_error_types():
    with pytest.raises(ValueError):
        parse_expression("import os")
    with pytest.raises(VisionTransportError):
        parse_expression("x")
    with pytest.raises(ExpressionError, match="no finite bound"):
        expression_constraint("dist")
    with pytest.raises(ExpressionError):
        expression_constraint("dist <= 1", lower=2.0)


def test_bind_folds_constants():
    e = parse_expression("v_bar**2 + abs(omega)*dist")
    b = e.bind(1.8, 1.8)
    lo, hi = b(np.array([1.0, 2.0]))
    assert lo == pytest.approx([3.24, 3.24]) and hi == pytest.approx([5.04, 6.84])
    assert b.depends_on_dist
    assert not parse_expression("v_bar + omega_bar").bind(1, 2).depends_on_dist
