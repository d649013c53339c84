"""Arithmetic expressions of a model file, checked without evaluating anything.

A model number may be written as a string of arithmetic in parameter names,
``"box_size_x/2"`` or ``"2/5*load_mass*sphere_radius**2"``: numbers, names,
``+ - * / **``, unary minus and parentheses — nothing else (no calls, no
attributes), so a model file cannot run code.  :func:`names` returns the
names an expression uses, :func:`constant` evaluates an expression of
numbers only in double precision (for a parameter's default such as
``"1.615 - 0.40"``).  The derivation turns checked expressions into SymPy
(:meth:`cranegen.codegen.kinematics.Symbols.expr`).
"""

from __future__ import annotations

import ast

_BINARY = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow)
_UNARY = (ast.UAdd, ast.USub)


class ExpressionError(ValueError):
    """An expression that is not plain arithmetic; the message says what is not allowed."""


def _tree(text: str) -> ast.expr:
    try:
        node = ast.parse(text.strip(), mode="eval").body
    except SyntaxError:
        raise ExpressionError(f"{text!r} is not an arithmetic expression") from None
    for sub in ast.walk(node):
        if isinstance(sub, (ast.BinOp, ast.UnaryOp, ast.Name, ast.Load)) or isinstance(sub, _BINARY + _UNARY):
            continue
        if isinstance(sub, ast.Constant) and isinstance(sub.value, (int, float)) and not isinstance(sub.value, bool):
            continue
        what = type(sub).__name__.lower()
        raise ExpressionError(f"{text!r} uses {what!r} (allowed: numbers, parameter names, + - * / **, parentheses)")
    for sub in ast.walk(node):
        if isinstance(sub, ast.BinOp) and not isinstance(sub.op, _BINARY):
            raise ExpressionError(f"{text!r} uses an operator other than + - * / **")
        if isinstance(sub, ast.UnaryOp) and not isinstance(sub.op, _UNARY):
            raise ExpressionError(f"{text!r} uses an operator other than unary + and -")
    return node


def names(text: str) -> list[str]:
    """The names ``text`` uses, in order of first appearance (an ExpressionError if it is not arithmetic)."""
    out: list[str] = []
    for sub in ast.walk(_tree(text)):
        if isinstance(sub, ast.Name) and sub.id not in out:
            out.append(sub.id)
    return out


def constant(text: str) -> float:
    """The value of an expression of numbers only, in double precision (``"1.615 - 0.40"``)."""
    node = _tree(text)
    used = names(text)
    if used:
        raise ExpressionError(f"{text!r} uses names ({', '.join(used)}); a default must be a number")

    def value(n: ast.expr) -> float:
        if isinstance(n, ast.Constant):
            return float(n.value)
        if isinstance(n, ast.UnaryOp):
            v = value(n.operand)
            return -v if isinstance(n.op, ast.USub) else v
        a, b = value(n.left), value(n.right)
        if isinstance(n.op, ast.Add):
            return a + b
        if isinstance(n.op, ast.Sub):
            return a - b
        if isinstance(n.op, ast.Mult):
            return a * b
        if isinstance(n.op, ast.Div):
            if b == 0.0:
                raise ExpressionError(f"{text!r} divides by zero")
            return a / b
        return a ** b

    return float(value(node))
