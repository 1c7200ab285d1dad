"""Interval evaluation of scalable-constraint expressions over the velocity box.

The compiler behind :meth:`.expressions.Expression.bind`: v and omega are the intervals
[-v_bar, v_bar] and [-omega_bar, omega_bar], dist is a point, and a validated expression
tree evaluates to [lo(dist), hi(dist)], with everything that does not depend on dist
folded to constants.
"""

from __future__ import annotations

import ast
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = ["bind_interval", "reduce_all"]


def reduce_all(fn, values):
    """fn(...fn(fn(values[0], values[1]), values[2])..., values[-1])."""
    out = values[0]
    for x in values[1:]:
        out = fn(out, x)
    return out


# A node is constant (lo, hi floats), a point (fn(d) -> array) or an
# interval (fn(d) -> (lo, hi)); ``nonneg`` records that every value is >= 0, which lets a
# product with a point skip the four-product min/max.


@dataclass(frozen=True)
class _Iv:
    kind: str  # "c" constant, "p" point, "i" interval
    lo: float = 0.0
    hi: float = 0.0
    fn: Callable | None = None
    nonneg: bool = False

    @property
    def is_point(self) -> bool:
        return self.kind == "p" or (self.kind == "c" and self.lo == self.hi)


def _const(lo, hi) -> _Iv:
    lo, hi = float(lo), float(hi)
    return _Iv("c", lo, hi, None, lo >= 0.0)


def _pfn(n: _Iv) -> Callable:
    """``d -> value`` of a point node."""
    if n.kind == "c":
        c = n.lo
        return lambda d: c
    return n.fn


def _ifn(n: _Iv) -> Callable:
    """``d -> (lo, hi)`` of any node."""
    if n.kind == "c":
        lo, hi = n.lo, n.hi
        return lambda d: (lo, hi)
    if n.kind == "p":
        f = n.fn

        def point_as_iv(d):
            x = f(d)
            return x, x
        return point_as_iv
    return n.fn


def _make(kind: str, fn: Callable, nonneg: bool, consts: bool) -> _Iv:
    """A node from its function; folded to a constant when all inputs are constant."""
    if consts:
        with np.errstate(all="ignore"):
            r = fn(None)
        if kind == "p":
            return _const(r, r)
        return _const(r[0], r[1])
    return _Iv(kind, fn=fn, nonneg=nonneg)


def _iv_mul(al, ah, bl, bh):
    p1, p2, p3, p4 = al * bl, al * bh, ah * bl, ah * bh
    return (np.minimum(np.minimum(p1, p2), np.minimum(p3, p4)),
            np.maximum(np.maximum(p1, p2), np.maximum(p3, p4)))


def _iv_recip(bl, bh):
    """1/[bl, bh]; the whole line if the interval contains 0."""
    with np.errstate(divide="ignore"):
        ok = (np.asarray(bl) > 0.0) | (np.asarray(bh) < 0.0)
        return (np.where(ok, 1.0 / np.where(ok, bh, 1.0), -np.inf),
                np.where(ok, 1.0 / np.where(ok, bl, 1.0), np.inf))


def _binop(op: ast.operator, a: _Iv, b: _Iv) -> _Iv:
    consts = a.kind == "c" and b.kind == "c"
    if isinstance(op, ast.Pow):
        return _pow(a, b.lo)
    if a.is_point and b.is_point:
        fa, fb = _pfn(a), _pfn(b)
        if isinstance(op, ast.Add):
            return _make("p", lambda d: fa(d) + fb(d), a.nonneg and b.nonneg, consts)
        if isinstance(op, ast.Sub):
            return _make("p", lambda d: fa(d) - fb(d), False, consts)
        if isinstance(op, ast.Mult):
            return _make("p", lambda d: fa(d) * fb(d), a.nonneg and b.nonneg, consts)
        return _make("p", lambda d: np.divide(fa(d), fb(d)), a.nonneg and b.nonneg, consts)
    fa, fb = _ifn(a), _ifn(b)
    if isinstance(op, ast.Add):
        def add(d):
            al, ah = fa(d)
            bl, bh = fb(d)
            return al + bl, ah + bh
        return _make("i", add, a.nonneg and b.nonneg, consts)
    if isinstance(op, ast.Sub):
        def sub(d):
            al, ah = fa(d)
            bl, bh = fb(d)
            return al - bh, ah - bl
        return _make("i", sub, False, consts)
    if isinstance(op, ast.Mult):
        nonneg = a.nonneg and b.nonneg
        # Fast paths: a constant interval times a non-negative point, or two non-negative
        # intervals: the bounds are the products of the matching ends.
        if nonneg or (a.kind == "c" and b.kind == "p" and b.nonneg) or \
                (b.kind == "c" and a.kind == "p" and a.nonneg):
            def mul_mono(d):
                al, ah = fa(d)
                bl, bh = fb(d)
                return al * bl, ah * bh
            return _make("i", mul_mono, nonneg, consts)

        def mul(d):
            al, ah = fa(d)
            bl, bh = fb(d)
            return _iv_mul(al, ah, bl, bh)
        return _make("i", mul, nonneg, consts)

    def div(d):
        al, ah = fa(d)
        rl, rh = _iv_recip(*fb(d))
        return _iv_mul(al, ah, rl, rh)
    return _make("i", div, a.nonneg and b.nonneg, consts)


def _pow(a: _Iv, p: float) -> _Iv:
    consts = a.kind == "c"
    integer = float(p).is_integer()
    even = integer and int(p) % 2 == 0
    if a.is_point:
        f = _pfn(a)
        if p == 2.0:
            return _make("p", lambda d: f(d) * f(d), True, consts)
        return _make("p", lambda d: np.power(f(d), p), a.nonneg or even, consts)
    fa = _ifn(a)
    if integer and p >= 0:
        if even:
            def pow_even(d):
                lo, hi = fa(d)
                plo, phi = np.power(lo, p), np.power(hi, p)
                mid = (np.asarray(lo) <= 0.0) & (np.asarray(hi) >= 0.0)
                return (np.where(mid, 0.0, np.minimum(plo, phi)), np.maximum(plo, phi))
            return _make("i", pow_even, True, consts)

        def pow_odd(d):
            lo, hi = fa(d)
            return np.power(lo, p), np.power(hi, p)
        return _make("i", pow_odd, a.nonneg, consts)

    # Negative or fractional exponent: defined on x > 0 (fractional: x >= 0); the interval
    # is clipped to that domain, and contains +-inf if it reaches 0 with p < 0.
    def pow_general(d):
        lo, hi = fa(d)
        with np.errstate(divide="ignore", invalid="ignore"):
            if integer:  # negative integer power: via 1/x^|p| on a sign-definite interval
                r = _iv_recip(lo, hi)
                return _pow_values(r[0], r[1], -p)
            lo = np.maximum(lo, 0.0)
            hi = np.maximum(hi, 0.0)
            plo, phi = np.power(lo, p), np.power(hi, p)
            return (plo, phi) if p > 0 else (phi, plo)
    return _make("i", pow_general, True, consts)


def _pow_values(lo, hi, p: float):
    """[lo, hi]^p for a non-negative integer p (used after a reciprocal)."""
    plo, phi = np.power(lo, p), np.power(hi, p)
    if int(p) % 2 == 0:
        mid = (np.asarray(lo) <= 0.0) & (np.asarray(hi) >= 0.0)
        return np.where(mid, 0.0, np.minimum(plo, phi)), np.maximum(plo, phi)
    return plo, phi


def _call(name: str, args: list[_Iv]) -> _Iv:
    consts = all(a.kind == "c" for a in args)
    if name in ("abs", "sqrt"):
        a = args[0]
        if a.is_point:
            f = _pfn(a)
            if name == "abs":
                return _make("p", lambda d: np.abs(f(d)), True, consts)
            return _make("p", lambda d: np.sqrt(np.maximum(f(d), 0.0)), True, consts)
        fa = _ifn(a)
        if name == "sqrt":
            def sqrt_iv(d):
                lo, hi = fa(d)
                return np.sqrt(np.maximum(lo, 0.0)), np.sqrt(np.maximum(hi, 0.0))
            return _make("i", sqrt_iv, True, consts)
        if a.nonneg:
            return a

        def abs_iv(d):
            lo, hi = fa(d)
            lo_a, hi_a = np.asarray(lo), np.asarray(hi)
            low = np.where(lo_a >= 0.0, lo_a, np.where(hi_a <= 0.0, -hi_a, 0.0))
            return low, np.maximum(np.abs(lo_a), np.abs(hi_a))
        return _make("i", abs_iv, True, consts)
    red = np.minimum if name == "min" else np.maximum
    nonneg = all(a.nonneg for a in args) if name == "min" else any(a.nonneg for a in args)
    if all(a.is_point for a in args):
        fs = [_pfn(a) for a in args]
        return _make("p", lambda d: reduce_all(red, [f(d) for f in fs]), nonneg, consts)
    fs = [_ifn(a) for a in args]

    def minmax(d):
        parts = [f(d) for f in fs]
        return reduce_all(red, [p[0] for p in parts]), reduce_all(red, [p[1] for p in parts])
    return _make("i", minmax, nonneg, consts)


def _interval(node: ast.AST, env: dict[str, _Iv]) -> _Iv:
    if isinstance(node, ast.Constant):
        return _const(node.value, node.value)
    if isinstance(node, ast.Name):
        return env[node.id]
    if isinstance(node, ast.UnaryOp):
        a = _interval(node.operand, env)
        if isinstance(node.op, ast.UAdd):
            return a
        if a.is_point:
            f = _pfn(a)
            return _make("p", lambda d: -f(d), False, a.kind == "c")
        fa = _ifn(a)

        def neg(d):
            lo, hi = fa(d)
            return -hi, -lo
        return _make("i", neg, False, a.kind == "c")
    if isinstance(node, ast.BinOp):
        return _binop(node.op, _interval(node.left, env), _interval(node.right, env))
    assert isinstance(node, ast.Call)
    return _call(node.func.id, [_interval(a, env) for a in node.args])


def bind_interval(tree: ast.AST, v_bar: float, omega_bar: float):
    """Compile a validated expression tree over the velocity box into ``d -> (lo, hi)``.

    Returns:
        (fn, depends_on_dist): fn(d) of an array of distances d (n,), m, gives (lo, hi),
        arrays (n,) or floats; floats (and depends_on_dist False) when the expression does
        not depend on dist.
    """
    env = {
        "v": _const(-v_bar, v_bar),
        "omega": _const(-omega_bar, omega_bar),
        "v_bar": _const(v_bar, v_bar),
        "omega_bar": _const(omega_bar, omega_bar),
        "dist": _Iv("p", fn=lambda d: d, nonneg=True),
    }
    node = _interval(tree, env)
    if node.kind == "c":
        lo, hi = node.lo, node.hi
        return (lambda d: (lo, hi)), False
    return _ifn(node), True
