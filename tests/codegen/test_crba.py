"""The composite-rigid-body mass matrix in body-local frames against the world-frame composite sums (docs/spec.md §5).

The generated code takes ``M`` from :func:`cranegen.codegen.crba.mass_matrix`
(the crane's block and the load's block, as :mod:`cranegen.codegen.derive`
assembles them); the route it replaced,
:func:`cranegen.codegen.energies.composite_mass_matrix`
(``M_jk = tr(Ω̂_j Ĉ_k Ω̂_kᵀ)`` in world pseudo-inertias), stays as the
reference.  For the paper's three loads and every load of the example model
files, at seeded random states with every parameter perturbed by up to ±5 %:

* the derivation's ``M`` equals the composite route over the whole tree to
  1e-10 relative (the whole matrix, and the load's block on its own scale);
* ``M`` is exactly symmetric, and the crane–load block is structurally zero.
"""

from __future__ import annotations

import numpy as np

from conftest import rel_err
from cranegen.codegen.crba import mass_matrix
from cranegen.codegen.energies import composite_mass_matrix
from derivation_cases import _evaluator, _states, case  # noqa: F401  (the fixture: the same models and states)


def test_crba_mass_matrix_equals_composite_sums(case):  # noqa: F811
    model, D = case
    bodies = tuple(model.bodies)
    ncr = len(model.crane_coordinates)
    evaluate = _evaluator(D, D.M, composite_mass_matrix(bodies, D.sym), mass_matrix(bodies, D.sym))
    for k, (q, qd, p) in enumerate(_states(model, 11)):
        M, M_ref, M_tree = evaluate(q, qd, p)
        assert rel_err(M.ravel(), M_ref.ravel()) <= 1e-10, k
        assert rel_err(M[ncr:, ncr:].ravel(), M_ref[ncr:, ncr:].ravel()) <= 1e-10, k  # the load on its own scale
        assert rel_err(M_tree.ravel(), M_ref.ravel()) <= 1e-10, k  # the whole tree in one pass
        assert np.array_equal(M, M.T), k


def test_crane_and_load_blocks_do_not_couple(case):  # noqa: F811
    model, D = case
    ncr = len(model.crane_coordinates)
    assert all(x == 0 for x in D.M[:ncr, ncr:]) and all(x == 0 for x in D.M[ncr:, :ncr])
