"""The rigid-finite-element cantilever in 8 parts against Euler–Bernoulli (benchmarks/cantilever.py, n = 8).

Built through the ordinary pipeline and measured with the generated
functions alone (statics, mass matrix, applied forces).  Tolerances, from
the analysis in docs/flexible-booms.md:

* tip deflection: the division gives ``δ_8 = δ_EB (1 − 1/256)``; measured to
  2e-5 of δ_EB (what is left is the geometric nonlinearity of a 1.5 mm
  deflection and the statics tolerance);
* slender elements (no rotary inertia of the section, as Euler–Bernoulli):
  ``f₁`` within 0.5 %, ``f₂`` within 1.5 % (second-order convergence: 0.36 % and
  1.26 % at n = 8, a quarter of that at n = 16);
* the elements as shipped (with the section's rotary inertia ρ ℓ J_u): ``f₁``
  within 1 % of Euler–Bernoulli, and below the slender value (rotary inertia
  lowers every frequency).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import cantilever  # noqa: E402


@pytest.mark.slow
@pytest.mark.audit
def test_cantilever_in_eight_parts(tmp_path):
    row = cantilever.measure(8, tmp_path)
    ratio = row["deflection"] / row["deflection_EB"]
    assert abs(ratio - (1 - 1 / (4 * 8**2))) <= 2e-5, ratio
    w_eb = row["omega_EB"]
    slender, shipped = row["omega_slender"], row["omega_shipped"]
    assert abs(slender[0] / w_eb[0] - 1) <= 0.005, slender[0] / w_eb[0]
    assert abs(slender[1] / w_eb[1] - 1) <= 0.015, slender[1] / w_eb[1]
    assert abs(shipped[0] / w_eb[0] - 1) <= 0.01, shipped[0] / w_eb[0]
    assert shipped[0] < slender[0] and shipped[1] < slender[1]


def test_example_numbers_are_the_benchmarks():
    """The script's L, E and section are the example file's (the table is of that file)."""
    text = cantilever.EXAMPLE.read_text()
    assert 'boom1 = { shape = "rhs", b = 0.360, h = 0.280, t = 0.006, E = 2.1e11, G = 8.1e10 }' in text
    assert 'length = 2.45' in text and "tip = { body = \"beam\", position = [2.45, 0, 0] }" in text
    assert cantilever.E == 2.1e11 and cantilever.L == 2.45
