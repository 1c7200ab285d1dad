"""The safe grammar of user-defined scalable constraints and its interval evaluation
(:func:`.constraint_set.scalable_2g`; the compiler is in :mod:`.intervals`).

A scenario file writes a constraint as text, e.g. ``v_bar**2 + abs(omega)*dist <= 8``.
The text is parsed with :mod:`ast` and checked against a whitelist; it is never passed to
eval/exec. Grammar:

* names ``v`` (m/s), ``omega`` (rad/s), ``v_bar``, ``omega_bar`` (the velocity box) and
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

from vision_transport.control.intervals import bind_interval, reduce_all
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
        try:
            finite = math.isfinite(float(node.value))
        except OverflowError:
            finite = False
        if not finite:
            raise ExpressionError(f"{text!r}: number out of range (numbers must be finite "
                                  "floats, |x| < 1.8e308)")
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
        if isinstance(node.op, ast.Pow) and not math.isfinite(_const_value(node.right, text)):
            raise ExpressionError(f"{text!r}: the exponent of ** is not a finite number")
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
    return lambda env: reduce_all(red, [g(env) for g in args])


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
    def tree(self) -> ast.AST:
        """The expression part's validated syntax tree (without the comparison)."""
        return self._tree

    @property
    def key(self) -> str:
        """A canonical form of the expression part (equal for equal ASTs)."""
        return ast.dump(self._tree)

    def evaluate(self, v, omega, dist, v_bar, omega_bar):
        """f(v, omega) + g(dist) at actual values (floats or broadcastable arrays)."""
        r = self._point_fn((v, omega, dist, v_bar, omega_bar))
        return float(r) if np.ndim(r) == 0 else r

    def bind(self, v_bar: float, omega_bar: float) -> BoundExpression:
        """Compile for fixed velocity bounds into a closure of dist only (done once).

        Paper: eq. (4a)

        The mixed constraint's decoupling, generalised by interval arithmetic (see the
        module docstring): [lo(dist), hi(dist)] bounds f(v, omega) + g(dist) over the
        velocity box.
        """
        fn, depends_on_dist = bind_interval(self._tree, v_bar, omega_bar)
        return BoundExpression(fn, depends_on_dist)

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
        value = float(_point(node)((0.0, 0.0, 0.0, 0.0, 0.0)))
    if math.isnan(value):
        raise ExpressionError(f"{text!r}: a constant part evaluates to NaN")
    return value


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


# ---------------------------------------------------------------------------------------
# Scalable constraints (their margins: constraint_set.scalable_2g)


@dataclass(frozen=True)
class ScalableConstraint:
    """A position-only scalable constraint lower <= g(p_i, neighbours) <= upper
    (:func:`.constraint_set.scalable_2g`).

    Attributes:
        g: ``g(p_i (2,), neighbours (n_nb, 2)) -> float``, both in the follower's body
            frame (p_i is the origin there, but g is evaluated at shifted p_i for the
            numerical gradient).
        lower, upper: bounds (-inf/inf for none).
        gamma: width of its Q function.
        grad: optional ``grad(p_i, neighbours) -> (2,)``, dg/dp_i; central differences
            (step ``h``) when None.
        name: label.
    """

    g: Callable
    lower: float = -math.inf
    upper: float = math.inf
    gamma: float = 0.5
    grad: Callable | None = None
    name: str = "scalable"
    h: float = 1e-6

    def value_grad(self, neighbours: np.ndarray) -> tuple[float, np.ndarray]:
        """(g, dg/dp_i) at p_i = 0."""
        origin = np.zeros(2)
        val = float(self.g(origin, neighbours))
        if self.grad is not None:
            return val, np.asarray(self.grad(origin, neighbours), dtype=float)
        h = self.h
        gx = (self.g(np.array([h, 0.0]), neighbours) - self.g(np.array([-h, 0.0]), neighbours))
        gy = (self.g(np.array([0.0, h]), neighbours) - self.g(np.array([0.0, -h]), neighbours))
        return val, np.array([gx, gy]) / (2.0 * h)


@dataclass(frozen=True)
class ExpressionConstraint:
    """A scalable constraint lower <= expr(v, omega, dist) <= upper from a scenario file
    (:func:`.constraint_set.scalable_2g`). Applies to every neighbour j in N_i with
    dist = ||^i p_j||."""

    expression: Expression
    lower: float
    upper: float
    gamma: float
    name: str = "scalable"


def expression_constraint(text: str, lower: float = -math.inf, upper: float = math.inf,
                          gamma: float = 0.5, name: str = "scalable") -> ExpressionConstraint:
    """Parse ``text``; bounds are the intersection of its comparison and lower/upper.

    Raises:
        ExpressionError: bad expression, no finite bound, or lower >= upper.
    """
    expr = parse_expression(text)
    lo, hi = max(lower, expr.lower), min(upper, expr.upper)
    if not (math.isfinite(lo) or math.isfinite(hi)):
        raise ExpressionError(f"{text!r}: no finite bound (write e.g. 'expr <= 8' or give "
                              "lower/upper)")
    if not lo < hi:
        raise ExpressionError(f"{text!r}: lower bound {lo} must be below upper bound {hi}")
    if not gamma > 0.0:
        raise ExpressionError(f"{text!r}: gamma must be > 0")
    return ExpressionConstraint(expr, lo, hi, float(gamma), name)
