"""Expressions of a model file evaluated at the parameter defaults without SymPy, bit for bit as SymPy does
(the description, and so every generated module's fingerprint, depends on these numbers)."""

from __future__ import annotations

import random

import pytest
import sympy as sp

from cranegen.model.expressions import NeedsSymPy, at_defaults


def _sympy(text: str, values: dict) -> float:
    return float(sp.parse_expr(text, local_dict={k: sp.Float(v, 17) for k, v in values.items()}))


@pytest.mark.parametrize("text", [
    "2/5*load_mass*sphere_radius**2", "load_mass*(box_size_x**2 + box_size_z**2)/12",
    "load_mass*(box_size_y**2 + box_size_z**2)/12", "-box_size_x/2", "box_size_z/2", "load_mass",
    "1/(3*box_size_x) - box_size_y", "2**-2*load_mass", "-(load_mass - 1000)**3/7",
])
def test_the_model_files_expressions_equal_sympy(text):
    values = {"load_mass": 1000.0, "sphere_radius": 0.4, "box_size_x": 1.0, "box_size_y": 0.5, "box_size_z": 0.7}
    got = at_defaults(text, values)
    assert got == _sympy(text, values)
    # double arithmetic differs from SymPy's 60 bits in some of these: the check can tell them apart
    assert isinstance(got, float)


def test_double_arithmetic_would_not_do():
    """The reason for the care: Python floats give another last bit for a load the paper uses."""
    from cranegen.model.file.reader import build_model

    values = {p.name: p.default for p in build_model("box").parameters}
    plain = values["load_mass"] * (values["box_size_x"] ** 2 + values["box_size_z"] ** 2) / 12
    exact = at_defaults("load_mass*(box_size_x**2 + box_size_z**2)/12", values)
    assert exact == 150.0 != plain


def test_random_expressions_equal_sympy():
    rng = random.Random(7)
    checked = 0
    for _ in range(1500):
        values = {f"a{i}": rng.choice([rng.uniform(-5, 5), rng.uniform(0, 1e-3), float(rng.randint(-3, 3)), 1.615])
                  for i in range(4)}

        def term(depth):
            if depth == 0 or rng.random() < 0.3:
                return rng.choice([f"a{rng.randint(0, 3)}", str(rng.randint(1, 12)),
                                   f"a{rng.randint(0, 3)}**{rng.randint(-2, 3)}", f"{rng.randint(1, 5)}**{rng.randint(-2, 2)}"])
            return f"({term(depth - 1)}{rng.choice('+-*/')}{term(depth - 1)})"

        text = ("-" if rng.random() < 0.3 else "") + term(3)
        try:
            want = _sympy(text, values)
        except (ZeroDivisionError, TypeError):
            continue
        try:
            got = at_defaults(text, values)
        except NeedsSymPy:  # a division by an exact zero: SymPy's answer (zoo, nan) is asked of SymPy
            continue
        assert got == want or (got != got and want != want), text
        checked += 1
    assert checked > 1400


@pytest.mark.parametrize("text", ["0.5*a", "a**0.5", "2**(1/2)*a", "a/(1-1)"])
def test_what_it_cannot_reproduce_it_hands_to_sympy(text):
    with pytest.raises(NeedsSymPy):
        at_defaults(text, {"a": 2.0})
