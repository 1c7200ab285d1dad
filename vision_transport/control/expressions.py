"""The safe grammar of user-defined scalable constraints (2g) and its interval evaluation.

A scenario file writes a constraint as text, e.g. ``v_bar**2 + abs(omega)*dist <= 8``.
The text is parsed with :mod:`ast` and checked against a whitelist; it is never passed to
eval/exec. Grammar:

* names ``v`` (m/s), ``omega`` (rad/s), ``v_bar``, ``omega_bar`` (the bounds of 2e) and
  ``dist`` = ||^i p_j|| (m; the constraint applies to every neighbour j in N_i);
* numbers; binary ``+ - * / **`` (the exponent must be a constant); unary ``-`` and ``+``;
  calls ``abs(x)``, ``sqrt(x)`` (of max(x, 0)), ``min(x, y, ...)``, ``max(x, y, ...)``;
* optionally one comparison at the top: ``expr <= c``, ``expr >= c``, ``c <= expr``,
  ``c1 <= expr <= c2`` (``<`` is read as ``<=``) with constant sides, giving the bounds.

Eq. (4a) decouples f(v, omega) from g(p_i, p_j) by bounding f over the velocity box
|v| <= v_bar, |omega| <= omega_bar. We generalise this by interval arithmetic: v and omega
are the intervals [-v_bar, v_bar] and [-omega_bar, omega_bar], dist is a point, and the
expression evaluates to [lo(dist), hi(dist)]; the constraint holds for every admissible
velocity iff lower <= lo and hi <= upper. For a separable f + g this is exactly (4a).
:meth:`Expression.bind` compiles the AST once into closures over numpy arrays of dist,
with everything that does not depend on dist folded to constants.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from vision_transport.errors import VisionTransportError

_VARIABLES = ("v", "omega", "v_bar", "omega_bar", "dist")
_FUNCTIONS = ("abs", "sqrt", "min", "max")
_MAX_LEN = 2000


class ExpressionError(VisionTransportError, ValueError):
    """A scalable-constraint expression outside the safe grammar (or malformed)."""


# ---------------------------------------------------------------------------------------
# Validation


def _describe(node: ast.AST) -> str:
    return type(node).__name__


def _check(node: ast.AST, text: str) -> None:
    """Raise ExpressionError unless ``node`` is in the grammar (recursively)."""
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, int | float):
            raise ExpressionError(f"{text!r}: only numbers are allowed, not {node.value!r}")
        return
    if isinstance(node, ast.Name):
        if node.id not in _VARIABLES:
            raise ExpressionError(f"{text!r}: unknown name {node.id!r} "
                                  f"(allowed: {', '.join(_VARIABLES)})")
        return
    if isinstance(node, ast.BinOp):
        if not isinstance(node.op, ast.Add | ast.Sub | ast.Mult | ast.Div | ast.Pow):
            raise ExpressionError(f"{text!r}: operator {_describe(node.op)} is not allowed "
                                  "(allowed: + - * / **)")
        _check(node.left, text)
        _check(node.right, text)
        if isinstance(node.op, ast.Pow) and _names(node.right):
            raise ExpressionError(f"{text!r}: the exponent of ** must be a constant")
        return
    if isinstance(node, ast.UnaryOp):
        if not isinstance(node.op, ast.USub | ast.UAdd):
            raise ExpressionError(f"{text!r}: unary {_describe(node.op)} is not allowed")
        _check(node.operand, text)
        return
    if isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name):
            raise ExpressionError(f"{text!r}: only calls of {', '.join(_FUNCTIONS)} are allowed")
        name = node.func.id
        if name not in _FUNCTIONS:
            raise ExpressionError(f"{text!r}: unknown function {name!r} "
                                  f"(allowed: {', '.join(_FUNCTIONS)})")
        if node.keywords:
            raise ExpressionError(f"{text!r}: keyword arguments are not allowed")
        if any(isinstance(a, ast.Starred) for a in node.args):
            raise ExpressionError(f"{text!r}: * arguments are not allowed")
        nargs = len(node.args)
        if name in ("abs", "sqrt") and nargs != 1:
            raise ExpressionError(f"{text!r}: {name}() takes one argument, got {nargs}")
        if name in ("min", "max") and nargs < 2:
            raise ExpressionError(f"{text!r}: {name}() takes at least two arguments")
        for a in node.args:
            _check(a, text)
        return
    if isinstance(node, ast.Attribute):
        raise ExpressionError(f"{text!r}: attribute access is not allowed")
    if isinstance(node, ast.Compare):
        raise ExpressionError(f"{text!r}: a comparison is only allowed at the top level")
    raise ExpressionError(f"{text!r}: {_describe(node)} is not allowed in an expression")


def _names(node: ast.AST) -> set[str]:
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}


# ---------------------------------------------------------------------------------------
# Point evaluation: env is (v, omega, dist, v_bar, omega_bar); works on floats and arrays.

_ENV_INDEX = {"v": 0, "omega": 1, "dist": 2, "v_bar": 3, "omega_bar": 4}


def _reduce(fn, values):
    out = values[0]
    for x in values[1:]:
        out = fn(out, x)
    return out


def _point(node: ast.AST) -> Callable:
    """Compile a validated node into ``f(env) -> value``."""
    if isinstance(node, ast.Constant):
        c = float(node.value)
        return lambda env: c
    if isinstance(node, ast.Name):
        k = _ENV_INDEX[node.id]
        return lambda env: env[k]
    if isinstance(node, ast.UnaryOp):
        f = _point(node.operand)
        if isinstance(node.op, ast.USub):
            return lambda env: -f(env)
        return f
    if isinstance(node, ast.BinOp):
        a, b = _point(node.left), _point(node.right)
        op = node.op
        if isinstance(op, ast.Add):
            return lambda env: a(env) + b(env)
        if isinstance(op, ast.Sub):
            return lambda env: a(env) - b(env)
        if isinstance(op, ast.Mult):
            return lambda env: a(env) * b(env)
        if isinstance(op, ast.Div):
            return lambda env: np.divide(a(env), b(env))
        return lambda env: np.power(a(env), b(env))
    assert isinstance(node, ast.Call)
    args = [_point(x) for x in node.args]
    name = node.func.id
    if name == "abs":
        f = args[0]
        return lambda env: np.abs(f(env))
    if name == "sqrt":
        f = args[0]
        return lambda env: np.sqrt(np.maximum(f(env), 0.0))
    red = np.minimum if name == "min" else np.maximum
    return lambda env: _reduce(red, [g(env) for g in args])


# ---------------------------------------------------------------------------------------
# Interval compilation. A node is constant (lo, hi floats), a point (fn(d) -> array) or an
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
        return _make("p", lambda d: _reduce(red, [f(d) for f in fs]), nonneg, consts)
    fs = [_ifn(a) for a in args]

    def minmax(d):
        parts = [f(d) for f in fs]
        return _reduce(red, [p[0] for p in parts]), _reduce(red, [p[1] for p in parts])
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


@dataclass(frozen=True)
class BoundExpression:
    """An expression compiled for fixed (v_bar, omega_bar): ``dist -> (lo, hi)``.

    Attributes:
        fn: ``fn(d)`` with d an array of distances (n,), m, returning (lo, hi), each an
            array (n,) or a float when the expression does not depend on dist.
        depends_on_dist: whether ``dist`` occurs in the expression.
    """

    fn: Callable = field(compare=False)
    depends_on_dist: bool

    def __call__(self, d):
        return self.fn(d)


@dataclass(frozen=True)
class Expression:
    """A parsed scalable-constraint expression (see the module docstring).

    Attributes:
        text: the source text.
        lower, upper: bounds from a top-level comparison (-inf/inf where none).
        names: the variables it uses.
    """

    text: str
    lower: float
    upper: float
    names: frozenset
    _tree: ast.AST = field(repr=False, compare=False)
    _point_fn: Callable = field(repr=False, compare=False)

    @property
    def key(self) -> str:
        """A canonical form of the expression part (equal for equal ASTs)."""
        return ast.dump(self._tree)

    def evaluate(self, v, omega, dist, v_bar, omega_bar):
        """f(v, omega) + g(dist) at actual values (floats or broadcastable arrays)."""
        r = self._point_fn((v, omega, dist, v_bar, omega_bar))
        return float(r) if np.ndim(r) == 0 else r

    def bind(self, v_bar: float, omega_bar: float) -> BoundExpression:
        """Compile for fixed velocity bounds into a closure of dist only (done once)."""
        env = {
            "v": _const(-v_bar, v_bar),
            "omega": _const(-omega_bar, omega_bar),
            "v_bar": _const(v_bar, v_bar),
            "omega_bar": _const(omega_bar, omega_bar),
            "dist": _Iv("p", fn=lambda d: d, nonneg=True),
        }
        node = _interval(self._tree, env)
        if node.kind == "c":
            lo, hi = node.lo, node.hi
            return BoundExpression(lambda d: (lo, hi), False)
        return BoundExpression(_ifn(node), True)

    def interval(self, dist, v_bar: float, omega_bar: float):
        """[lo, hi] of the expression over |v| <= v_bar, |omega| <= omega_bar at ``dist``.

        Returns floats for a scalar dist, arrays for an array.
        """
        d = np.asarray(dist, dtype=float)
        lo, hi = self.bind(v_bar, omega_bar)(d)
        if d.ndim == 0:
            return float(lo), float(hi)
        return np.broadcast_to(lo, d.shape).copy(), np.broadcast_to(hi, d.shape).copy()


def _const_value(node: ast.AST, text: str) -> float:
    if _names(node):
        raise ExpressionError(f"{text!r}: the bound of a comparison must be a constant")
    with np.errstate(all="ignore"):
        return float(_point(node)((0.0, 0.0, 0.0, 0.0, 0.0)))


def parse_expression(text: str) -> Expression:
    """Parse ``text`` in the safe grammar.

    Raises:
        ExpressionError: syntax error, a name/function/operator outside the whitelist,
            attribute access, a non-constant exponent or bound.
    """
    if not isinstance(text, str):
        raise ExpressionError(f"expected a string, got {type(text).__name__}")
    if len(text) > _MAX_LEN:
        raise ExpressionError(f"expression longer than {_MAX_LEN} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval").body
    except SyntaxError as exc:
        raise ExpressionError(f"{text!r}: syntax error ({exc.msg})") from None
    except (RecursionError, MemoryError, ValueError):
        raise ExpressionError(f"{text!r}: cannot parse") from None
    lower, upper = -math.inf, math.inf
    if isinstance(tree, ast.Compare):
        operands = [tree.left, *tree.comparators]
        dyn = [k for k, o in enumerate(operands) if _names(o)]
        if len(dyn) != 1 or len(tree.ops) > 2:
            raise ExpressionError(f"{text!r}: a comparison must have one expression and "
                                  "constant bounds, e.g. 'expr <= 8' or '1 <= expr <= 8'")
        m = dyn[0]
        for k, op in enumerate(tree.ops):
            if not isinstance(op, ast.Lt | ast.LtE | ast.Gt | ast.GtE):
                raise ExpressionError(f"{text!r}: comparison {_describe(op)} is not allowed "
                                      "(use <=, >=, <, >)")
            if k + 1 == m:  # const op expr
                _check(operands[k], text)
                c = _const_value(operands[k], text)
                if isinstance(op, ast.Lt | ast.LtE):
                    lower = max(lower, c)
                else:
                    upper = min(upper, c)
            elif k == m:  # expr op const
                _check(operands[k + 1], text)
                c = _const_value(operands[k + 1], text)
                if isinstance(op, ast.Lt | ast.LtE):
                    upper = min(upper, c)
                else:
                    lower = max(lower, c)
            else:
                raise ExpressionError(f"{text!r}: every comparison must involve the expression")
        tree = operands[m]
    try:
        _check(tree, text)
        point_fn = _point(tree)
    except RecursionError:
        raise ExpressionError(f"{text!r}: expression nested too deeply") from None
    if not lower <= upper:
        raise ExpressionError(f"{text!r}: lower bound {lower} exceeds upper bound {upper}")
    return Expression(text, lower, upper, frozenset(_names(tree)), tree, point_fn)
