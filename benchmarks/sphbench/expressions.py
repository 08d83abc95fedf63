"""Arithmetic expressions in case files: ``"2 * a"``, ``"H * tan(radians(theta_deg))"``.

Only numbers, names of the case's parameters, + - * / ** and the functions in
:data:`FUNCTIONS` are allowed; anything else is refused (nothing is ever
passed to ``eval``).
"""
from __future__ import annotations

import ast
import math
import operator

FUNCTIONS = {
    "sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "tan": math.tan,
    "radians": math.radians, "degrees": math.degrees, "exp": math.exp, "log": math.log,
    "min": min, "max": max, "abs": abs, "ceil": math.ceil, "floor": math.floor,
}
CONSTANTS = {"pi": math.pi}
_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNARY = {ast.USub: operator.neg, ast.UAdd: operator.pos}


#: the longest expression accepted (the longest in the shipped cases is about 200 characters)
MAX_LENGTH = 1000
#: names an expression may not rebind ([parameters] named like these are refused)
RESERVED = frozenset(FUNCTIONS) | frozenset(CONSTANTS) | {"spacing"}


class ExpressionError(ValueError):
    pass


def _parse(text: str) -> ast.Expression:
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"expression of {len(text)} characters (at most {MAX_LENGTH}): {text[:40]!r}...")
    try:
        return ast.parse(" ".join(text.split()), mode="eval")     # a TOML multi-line string is one expression
    except (SyntaxError, ValueError, RecursionError, MemoryError) as exc:
        # ValueError: an integer literal of thousands of digits; RecursionError: nesting
        raise ExpressionError(f"cannot parse expression {text[:80]!r}") from None


def names_in(text: str) -> set[str]:
    """The names an expression refers to (functions excluded)."""
    tree = _parse(text)
    called = {id(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and id(n) not in called}


def evaluate(text: str, names: dict[str, float]) -> float:
    """The value of ``text`` with ``names`` bound; :class:`ExpressionError` if not allowed."""
    tree = _parse(text)

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return float(node.value)
        if isinstance(node, ast.Name):
            if node.id in names:
                return float(names[node.id])
            if node.id in CONSTANTS:
                return CONSTANTS[node.id]
            raise ExpressionError(f"unknown name '{node.id}' in {text!r}; parameters: {', '.join(sorted(names)) or 'none'}")
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            r = _BINOPS[type(node.op)](ev(node.left), ev(node.right))
            if not isinstance(r, float):    # a negative number to a fractional power
                raise ExpressionError(f"cannot evaluate {text[:80]!r}: {ast.unparse(node)[:60]!r} is not a real number")
            return r
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            return _UNARY[type(node.op)](ev(node.operand))
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in FUNCTIONS
                and not node.keywords):
            return float(FUNCTIONS[node.func.id](*[ev(a) for a in node.args]))
        raise ExpressionError(f"not allowed in an expression: {ast.unparse(node)!r} in {text!r}")

    try:
        value = ev(tree)
    except (ZeroDivisionError, OverflowError, ValueError, TypeError, RecursionError, MemoryError) as exc:
        if isinstance(exc, ExpressionError):
            raise
        raise ExpressionError(f"cannot evaluate {text[:80]!r}: {exc or type(exc).__name__}") from None
    if not isinstance(value, float):        # (-1) ** 0.5 is complex
        raise ExpressionError(f"cannot evaluate {text[:80]!r}: the result is not a real number ({value!r})")
    return value
