"""The body-frame Newton–Euler recursion against the world-frame composite sums (docs/spec.md §5).

The generated code takes the Coriolis, gyroscopic and centrifugal terms
``e`` from :func:`cranegen.codegen.rnea.bias_forces`; the route it
replaced, :func:`cranegen.codegen.energies.composite_bias_forces`
(``e_j = tr(Ω̂_j Ŝ_j)`` in world pseudo-inertias), stays as the reference.
For the paper's three loads and every load of the example model files, at
seeded random states with every parameter perturbed by up to ±5 %:

* the derivation's ``e`` equals the composite route to 1e-9 relative (the
  whole vector, and the load's rows on their own scale);
* with the world accelerating at ``+g e_z`` the recursion gives ``e − Q_g``
  (gravity as :mod:`cranegen.codegen.energies` derives it);
* ``e`` is exactly zero at ``q̇ = 0``, and structurally zero for a point mass's coordinates.

(``tests/codegen/test_derivation.py`` checks the compiled ``e`` against the
independent ``Ṁq̇ − ∂E_k/∂q`` of ``conftest.ReferenceModel``.)
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from conftest import rel_err
from derivation_cases import _evaluator, _states, case  # noqa: F401  (the fixture: the models and states)
from cranegen.codegen.energies import composite_bias_forces, inertial_terms
from cranegen.codegen.rnea import bias_forces


def test_recursive_e_equals_composite_sums(case):
    model, D = case
    bodies = tuple(model.bodies)
    ncr = len(model.crane_coordinates)
    evaluate = _evaluator(D, D.e, composite_bias_forces(bodies, D.sym))
    for k, (q, qd, p) in enumerate(_states(model, 7)):
        e, e_ref = evaluate(q, qd, p)
        assert rel_err(e, e_ref) <= 1e-9, k
        assert rel_err(e[ncr:], e_ref[ncr:]) <= 1e-9, k  # the load on its own (much smaller) scale


def test_recursion_with_gravity_is_e_minus_gravity_forces(case):
    """The world accelerating at ``+g e_z`` brings gravity in: the recursion then gives ``e − Q_g``."""
    model, D = case
    bodies = tuple(model.bodies)
    g = sp.Symbol("gravity", real=True)
    terms = inertial_terms(bodies, D.sym)
    evaluate = _evaluator(D, bias_forces(bodies, D.sym, g), terms.e - terms.Q_gravity)
    for k, (q, qd, p) in enumerate(_states(model, 8)):
        got, want = evaluate(q, qd, p)
        assert rel_err(got, want) <= 1e-9, k


def test_e_vanishes_at_rest_and_for_a_point_mass(case):
    """Quadratic in ``q̇`` without a constant part (exactly 0 at ``q̇ = 0``); a point mass on
    translations has no terms at all (structurally zero rows)."""
    model, D = case
    evaluate = _evaluator(D, D.e)
    for q, qd, p in _states(model, 9):
        assert np.all(evaluate(q, 0.0 * qd, p)[0] == 0.0)
    load = model.body(model.load_body)
    if all(j.kind[0] == "T" for j in load.joints) and all(sp.sympify(c) == 0 for c in load.inertia.com):
        ncr = len(model.crane_coordinates)
        assert all(x == 0 for x in D.e[ncr:])
