"""The energy audit of a :class:`~cranegen.engine.integrate.Run`: its relative balance has a scale that is not zero.

``energy_balance_relative = max|E − E(0) − W_c + W_d| / max(max|E − E(0)|, max|W_c|, max|W_d|)``
on recorded columns made up here, so each case knows its answer.
"""

import numpy as np
import pytest

from cranegen.engine.integrate import Run, RunStatus


def _run(E, W_c, W_d) -> Run:
    names = ["E_mechanical", "W_constraint", "W_dissipated", "Phi_a"]
    Y = np.column_stack([E, W_c, W_d, np.full(len(E), 3e-12)])
    return Run(variant="toy", step=0.1, t=np.arange(len(E)) * 0.1, X=np.zeros((len(E), 1)), Y=Y, state_names=["x"],
               output_names=names, output_units=["J", "J", "J", "m"], coordinate_units=["m"], statics={},
               wall_time=0.0, status=RunStatus.COMPLETE, phi_columns=(3, 4))


def test_a_run_without_constraint_work_is_measured_against_its_change_of_energy():
    # a free swing losing 40 J to damping, its balance off by 2e-7 J, its constraint work of rounding size
    W_d = np.array([0.0, 10.0, 25.0, 40.0])
    E = 500.0 - W_d + np.array([0.0, 1e-7, -2e-7, 0.0])
    audit = _run(E, np.array([0.0, 1e-18, -2e-18, 0.0]), W_d).audit()
    assert audit["energy_balance_max_abs_J"] == pytest.approx(2e-7, rel=1e-6)
    assert audit["energy_balance_scale_J"] == 40.0  # the largest |E − E(0)| (= the dissipated work)
    assert audit["energy_balance_relative"] == pytest.approx(2e-7 / 40.0, rel=1e-6)
    assert audit["constraint_work_max_abs_J"] == 2e-18
    assert audit["max_constraint_residual"] == 3e-12


def test_the_constraint_work_is_the_scale_when_it_is_the_largest_term():
    W_c = np.array([0.0, 300.0, 1000.0, 900.0])
    W_d = np.array([0.0, 1.0, 2.0, 5.0])
    E = 20.0 + W_c - W_d + np.array([0.0, 0.0, 4e-6, 0.0])
    audit = _run(E, W_c, W_d).audit()
    assert audit["energy_balance_scale_J"] == 1000.0
    assert audit["energy_balance_relative"] == pytest.approx(4e-6 / 1000.0, rel=1e-6)


def test_a_run_at_rest_balances_exactly():
    still = np.zeros(5)
    audit = _run(still + 7.0, still, still).audit()
    assert audit["energy_balance_relative"] == 0.0 and audit["energy_balance_scale_J"] == 0.0
