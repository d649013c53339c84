"""Arithmetic expressions of a model file, checked without evaluating anything.

A model number may be written as a string of arithmetic in parameter names,
``"box_size_x/2"`` or ``"2/5*load_mass*sphere_radius**2"``: numbers, names,
``+ - * / **``, unary minus and parentheses — nothing else (no calls, no
attributes), so a model file cannot run code.  :func:`names` returns the
names an expression uses, :func:`constant` evaluates an expression of
numbers only in double precision (for a parameter's default such as
``"1.615 - 0.40"``), :func:`at_defaults` one with names as the description
has always evaluated it (SymPy's 17-digit arithmetic, without SymPy).  The derivation turns checked expressions into SymPy
(:meth:`cranegen.codegen.kinematics.Symbols.expr`).
"""

from __future__ import annotations

import ast
from fractions import Fraction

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
    used = names(text)
    if used:
        raise ExpressionError(f"{text!r} uses names ({', '.join(used)}); a default must be a number")
    return evaluate(text, {})


def evaluate(text: str, values: dict[str, float]) -> float:
    """The value of a checked expression with its names bound to ``values``, in double precision.

    Used where a model's geometry is needed as numbers without SymPy (the
    drawing of :mod:`cranegen.model.drawing`); a name missing from ``values``
    is an :class:`ExpressionError` that names it.
    """
    node = _tree(text)

    def value(n: ast.expr) -> float:
        if isinstance(n, ast.Constant):
            return float(n.value)
        if isinstance(n, ast.Name):
            if n.id not in values:
                raise ExpressionError(f"{text!r} uses {n.id!r}, which has no value")
            return float(values[n.id])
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


class NeedsSymPy(Exception):
    """:func:`at_defaults` cannot reproduce SymPy's value of this expression without SymPy."""


def at_defaults(text: str, defaults: dict[str, float]) -> float:
    """The value of ``text`` with every name at ``defaults``, bit for bit as SymPy computes it.

    The description of a model (and so the fingerprint of every generated
    module) has always evaluated expressions in SymPy: each name a 17-digit
    ``Float`` (60 bits), integer literals exact, every operation of Python's
    evaluation order rounded to the larger precision of its operands, the
    result rounded once to a double.  This does the same with mpmath's
    number layer, without importing SymPy.  A float literal or a
    non-integer power raises :class:`NeedsSymPy`: the caller then asks SymPy.
    """
    from mpmath import libmp

    rnd = libmp.round_nearest
    try:
        result = _SymPyArithmetic(text, defaults).value(_tree(text))
    except ZeroDivisionError:
        raise NeedsSymPy(text) from None
    if isinstance(result, Fraction):
        return libmp.to_float(libmp.from_rational(result.numerator, result.denominator, 53, rnd))
    sign, man, exp, bc = result[0]
    return libmp.to_float(libmp.normalize(sign, man, exp, bc, 53, rnd) if man else result[0])


class _SymPyArithmetic:
    """SymPy's arithmetic of one expression ``text`` in mpmath's number layer (:func:`at_defaults`).

    A value is a :class:`~fractions.Fraction` (SymPy's Integer and Rational) or a pair ``(mpf, prec)``
    (SymPy's Float: each name at ``defaults`` a 17-digit Float, 60 bits); an operation is rounded to the
    larger precision of its operands, as ``Float.__add__`` & co. round it.
    """

    def __init__(self, text: str, defaults: dict[str, float]):
        from mpmath import libmp

        self.text, self.defaults, self.libmp = text, defaults, libmp
        self.rnd = libmp.round_nearest
        self.prec60 = libmp.dps_to_prec(17)

    def as_mpf(self, x, prec):
        if isinstance(x, Fraction):
            return self.libmp.from_rational(x.numerator, x.denominator, prec, self.rnd)
        return x[0]

    def float_op(self, op, a, b):
        """Float on the left, as Float.__add__ & co. compute it."""
        prec = max(a[1], b[1]) if isinstance(b, tuple) else a[1]
        return op(a[0], self.as_mpf(b, prec), prec, self.rnd), prec

    def zero_is_integer(self, x):
        """Float._new gives SymPy's Integer zero for a zero result."""
        return Fraction(0) if isinstance(x, tuple) and x[0] == self.libmp.fzero else x

    def binary(self, kind: str, a, b):
        """``a <kind> b`` for the AST operator names Add, Sub, Mult, Div and Pow."""
        if isinstance(a, Fraction) and isinstance(b, Fraction):
            return self._rational(kind, a, b)
        if kind == "Pow":
            return self._float_power(a, b)
        libmp = self.libmp
        if isinstance(a, tuple):
            op = {"Add": libmp.mpf_add, "Sub": libmp.mpf_sub, "Mult": libmp.mpf_mul, "Div": libmp.mpf_div}[kind]
            return self.zero_is_integer(self.float_op(op, a, b))
        # a rational on the left of a Float: Rational.__add__ & co. hand the operation to the Float
        if kind == "Add":
            return self.binary("Add", b, a)
        if kind == "Mult":
            return self.binary("Mult", b, a)
        if kind == "Sub":  # -other + self
            return self.binary("Add", (libmp.mpf_neg(b[0]), b[1]), a)
        inverse = self.zero_is_integer((libmp.mpf_pow_int(b[0], -1, b[1], self.rnd), b[1]))  # self*(1/other)
        return self.binary("Mult", inverse, a) if isinstance(inverse, tuple) else a * inverse

    def _rational(self, kind: str, a: Fraction, b: Fraction) -> Fraction:
        """Exact arithmetic of two rationals (a non-integer power is SymPy's to do)."""
        if kind == "Pow":
            if b.denominator != 1:
                raise NeedsSymPy(self.text)
            return a ** int(b)
        if kind == "Add":
            return a + b
        if kind == "Sub":
            return a - b
        return a * b if kind == "Mult" else a / b

    def _float_power(self, a, b):
        """A Float to an integer power (a rational base or another exponent is SymPy's to do)."""
        if not (isinstance(b, Fraction) and b.denominator == 1) or isinstance(a, Fraction):
            raise NeedsSymPy(self.text)
        e = int(b)
        if e == 0:
            return Fraction(1)
        if e == 1:
            return a
        return self.zero_is_integer((self.libmp.mpf_pow_int(a[0], e, a[1], self.rnd), a[1]))

    def value(self, n: ast.expr):
        """The value of the expression tree ``n`` (a float literal is SymPy's to do)."""
        if isinstance(n, ast.Constant):
            if isinstance(n.value, float):
                raise NeedsSymPy(self.text)
            return Fraction(n.value)
        if isinstance(n, ast.Name):
            return self.libmp.from_float(float(self.defaults[n.id]), self.prec60, self.rnd), self.prec60
        if isinstance(n, ast.UnaryOp):
            v = self.value(n.operand)
            if isinstance(n.op, ast.UAdd):
                return v
            return -v if isinstance(v, Fraction) else self.zero_is_integer((self.libmp.mpf_neg(v[0]), v[1]))
        return self.binary(type(n.op).__name__, self.value(n.left), self.value(n.right))
