"""What the drive laws cost the box's ``rhs``: every branch runs at every call, so the branches must be cheap.

CasADi's ``SX`` code has no jumps (:mod:`cranegen.codegen.drives`): a drive
that may follow any of four laws evaluates all four at every ``rhs`` call.
The laws share one sine and cosine per drive (of the angle the chosen law
needs) and the quintic is evaluated in factored form; these tests fail when
a change of the laws makes the box ``rhs`` dearer again (it was 5226 CasADi
instructions, 32 of its sines and cosines the drives', before).
"""

import casadi as ca
import pytest
import sympy as sp

from cranegen.codegen.build import function_set
from cranegen.codegen.drives import quintic
from cranegen.codegen.lower import Held

#: CasADi instructions (``Function.n_instructions()``) of the box's ``rhs`` with the shared angle and the
#: factored quintic; 5226 before (docs/speed.md)
BOX_RHS_INSTRUCTIONS = 5155


@pytest.fixture(scope="module")
def box():
    return {r.role: r.function for r in function_set("box").registered}


def _count(f: ca.Function, *ops) -> int:
    return sum(1 for k in range(f.n_instructions()) if f.instruction_id(k) in ops)


def test_box_rhs_has_at_most_the_instructions_of_the_shared_angle_build(box):
    assert box["rhs"].n_instructions() <= BOX_RHS_INSTRUCTIONS


def test_each_drive_evaluates_one_sine_and_one_cosine_whatever_its_law(box):
    ref = box["drive_reference"]
    drives = ref.size1_out(0)
    assert drives == 4
    assert _count(ref, ca.OP_SIN) == drives and _count(ref, ca.OP_COS) == drives


def test_the_box_rhs_takes_no_more_sines_and_cosines_than_its_driven_form_plus_the_drives(box):
    """``rhs_driven`` is ``rhs`` with the drive reference as an input: the difference is the drives' trigonometry."""
    trig = (ca.OP_SIN, ca.OP_COS)
    assert _count(box["rhs"], *trig) - _count(box["rhs_driven"], *trig) <= 2 * 4


def test_the_factored_quintic_is_the_quintic_and_its_derivatives():
    x = sp.Symbol("x")
    s, sd, sdd = (sp.expand(e.replace(lambda n: isinstance(n, Held), lambda n: n.args[0])) for e in quintic(x))
    assert sp.expand(s - (10 * x**3 - 15 * x**4 + 6 * x**5)) == 0
    assert sp.expand(sp.diff(s, x) - sd) == 0 and sp.expand(sp.diff(sd, x) - sdd) == 0
