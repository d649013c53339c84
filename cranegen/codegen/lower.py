"""Stage 3 — lower SymPy expressions to CasADi ``SX`` graphs.

A memoized walker maps every SymPy node to one ``SX`` node, so sub-trees
that SymPy shares become shared CasADi nodes.  Arguments are visited in
SymPy's canonical ``args`` order, which depends neither on the hash seed nor
on dict order: the same model gives the same graph, and so the same C bytes.

Before lowering, every free symbol is checked against the declared inputs
(coordinates, velocities, time, parameters); an undeclared one is named.
"""

from __future__ import annotations

import casadi as ca
import sympy as sp


class UndeclaredSymbolError(ValueError):
    """An expression uses a symbol that is not an input of the function."""


class Held(sp.Function):
    """``Held(x)`` means ``x``; it only keeps SymPy from flattening ``x`` into an enclosing sum or product.

    SymPy flattens a sum inside a sum (and a product inside a product), so a
    recursion of plain expressions repeats every partial sum in every later
    one; a held partial sum stays one node, which the lowering shares.
    Printers (``lambdify``) print the argument in parentheses; ``Held`` of a
    number or a symbol is that number or symbol.  (SymPy's own
    ``UnevaluatedExpr`` does the same, but ``cse`` — and so ``lambdify(cse=True)``
    — miscomputes expressions holding it, sympy/sympy#24818.)
    """

    nargs = 1

    @classmethod
    def eval(cls, x):
        if x.is_Atom:
            return x
        return None

    def _eval_is_real(self):
        return self.args[0].is_real

    def fdiff(self, argindex=1):
        return sp.Integer(1)

    def _eval_evalf(self, prec):
        return self.args[0].evalf(prec)

    def _code(self, printer, *args, **kwargs) -> str:
        return f"({printer._print(self.args[0])})"

    _numpycode = _pythoncode = _lambdacode = _mpmathcode = _code


def hold(x: sp.Expr) -> sp.Expr:
    """``x`` with its sum or product held (:class:`Held`); a numeric factor stays outside, so
    signs and scale factors still combine, and numbers and symbols pass through."""
    if not (x.is_Add or x.is_Mul):
        return x
    c, rest = x.as_coeff_Mul()
    if rest.is_Add or rest.is_Mul:
        rest = Held(rest)
    return c * rest


def hold_entries(m: sp.Matrix) -> sp.Matrix:
    """``m`` with each entry held (:func:`hold`)."""
    return m.applyfunc(hold)


class SympyToCasadi:
    """Translate SymPy expressions into CasADi ``SX`` over fixed inputs.

    Parameters
    ----------
    inputs : dict
        ``sympy.Symbol`` → ``casadi.SX`` scalar for every allowed symbol.
    """

    def __init__(self, inputs: dict):
        self.inputs = dict(inputs)
        self.memo: dict = {}

    # -- public ---------------------------------------------------------
    def matrix(self, m: sp.Matrix, what: str = "expression") -> ca.SX:
        rows, cols = m.shape
        out = ca.SX(rows, cols)
        for i in range(rows):
            for j in range(cols):
                v = m[i, j]
                if v != 0:
                    out[i, j] = self.scalar(v, f"{what}[{i}, {j}]")
        return out

    def scalar(self, e, what: str = "expression") -> ca.SX:
        """Lower one expression; an undeclared symbol raises, naming it and ``what``.

        The check happens during the memoized walk, so it visits every shared
        node once (SymPy's ``free_symbols`` walks the tree, not the DAG).
        """
        try:
            return self._walk(sp.sympify(e))
        except UndeclaredSymbolError as err:
            raise UndeclaredSymbolError(f"{what}: {err}") from None

    def _walk(self, e) -> ca.SX:
        # An explicit stack instead of recursion: the trees are deep.
        stack = [(e, False)]
        memo = self.memo
        while stack:
            node, ready = stack.pop()
            if node in memo:
                continue
            if not ready and node.args and not node.is_Symbol:
                stack.append((node, True))
                for a in reversed(self._children(node)):
                    if a not in memo:
                        stack.append((a, False))
                continue
            memo[node] = self._convert(node)
        return memo[e]

    # -- node conversion ------------------------------------------------
    @staticmethod
    def _children(node):
        if isinstance(node, sp.Piecewise):
            out = []
            for expr, cond in node.args:
                out.append(expr)
                if cond is not sp.true:
                    out.append(cond)
            return out
        return list(node.args)

    def _convert(self, node) -> ca.SX:
        m = self.memo
        if node.is_Symbol:
            try:
                return self.inputs[node]
            except KeyError:
                raise UndeclaredSymbolError(
                    f"symbol {node.name} is missing from the argument sequences "
                    f"(declared: coordinates, velocities, t, parameters)") from None
        if node.is_Number or node is sp.pi or node.is_NumberSymbol:
            return ca.SX(float(node))
        if node is sp.true:
            return ca.SX(1)
        if node is sp.false:
            return ca.SX(0)
        args = node.args
        if isinstance(node, Held):
            return m[args[0]]
        if node.is_Add:
            acc = m[args[0]]
            for a in args[1:]:
                acc = acc + m[a]
            return acc
        if node.is_Mul:
            acc = m[args[0]]
            for a in args[1:]:
                acc = acc * m[a]
            return acc
        if node.is_Pow:
            base, ex = m[args[0]], args[1]
            if ex.is_Integer:
                k = int(ex)
                if k == 2:
                    return base**2
                if k == -1:
                    return 1 / base
                if k == -2:
                    return 1 / base**2
                return ca.constpow(base, k)
            if ex == sp.Rational(1, 2):
                return ca.sqrt(base)
            if ex == sp.Rational(-1, 2):
                return 1 / ca.sqrt(base)
            if ex == sp.Rational(-3, 2):
                return 1 / (base * ca.sqrt(base))
            return ca.power(base, m[args[1]])
        fn = {sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.exp: ca.exp, sp.log: ca.log,
              sp.Abs: ca.fabs, sp.sign: ca.sign}.get(node.func)
        if fn is not None:
            return fn(m[args[0]])
        if isinstance(node, sp.Piecewise):
            # evaluate from the last branch backwards: if c1 then e1 else (if c2 …)
            result = None
            for expr, cond in reversed(args):
                val = m[expr]
                if cond is sp.true or result is None:
                    result = val if cond is sp.true else ca.if_else(m[cond], val, 0)
                else:
                    result = ca.if_else(m[cond], val, result)
            return result
        folds = {sp.And: ca.logic_and, sp.Or: ca.logic_or, sp.Max: ca.fmax, sp.Min: ca.fmin}
        for kind, op in folds.items():
            if isinstance(node, kind):
                acc = m[args[0]]
                for a in args[1:]:
                    acc = op(acc, m[a])
                return acc
        if isinstance(node, sp.StrictGreaterThan):
            return m[args[0]] > m[args[1]]
        if isinstance(node, sp.GreaterThan):
            return m[args[0]] >= m[args[1]]
        if isinstance(node, sp.StrictLessThan):
            return m[args[0]] < m[args[1]]
        if isinstance(node, sp.LessThan):
            return m[args[0]] <= m[args[1]]
        raise NotImplementedError(f"no CasADi lowering for SymPy node {node.func.__name__}")
