"""The batched block (generated ``<variant>_batch.c``): every lane equals a single run bit for bit."""

import numpy as np
import pytest

from cranegen.engine.batched import batch_lanes, integrate_many
from cranegen.engine.integrate import RunStatus, integrate
from cranegen.errors import NumericalFailure
from cranegen.generated import box, lumped, sphere

MASSES = (700.0, 1000.0, 1600.0, 2300.0, 2900.0)  # five runs: a full group of four and one padded


def _same(a, b):
    assert a.status == b.status
    assert a.failure == b.failure
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.X, b.X)  # bit for bit, not to a tolerance
    np.testing.assert_array_equal(a.Y, b.Y)
    assert a.statics == b.statics


# the box's batch unit compiles for half a minute: its lanes are checked in make audit (the generator is
# the same for every variant; lumped and sphere keep the check in make test)
@pytest.mark.parametrize("module, step", [(lumped, 1e-3), (sphere, 2.5e-4),
                                          pytest.param(box, 2.5e-4, marks=pytest.mark.audit)])
def test_every_lane_equals_its_single_run(module, step):
    assert batch_lanes(module) == module.BATCH_LANES == 4
    ps = [module.parameters(load_mass=m) for m in MASSES]
    t_ends = [0.4, 0.3, 0.4, 0.25, 0.4]  # a run that ends first keeps only its own rows
    many = integrate_many(module, ps, step, 1e-3, t_ends)
    for p, t_end, run in zip(ps, t_ends, many):
        _same(run, integrate(module, p, step, 1e-3, t_end))
        assert run.complete and run.extra["lanes"] == 4


def test_diverged_lanes_stop_where_their_single_runs_stop():
    # a residual bound so tight that the runs fail at different moments while the others go on
    ps = [lumped.parameters(load_mass=m) for m in MASSES]
    bound = 2e-13
    many = integrate_many(lumped, ps, 1e-3, 1e-3, [0.5] * len(ps), max_residual=bound)
    singles = [integrate(lumped, p, 1e-3, 1e-3, 0.5, max_residual=bound) for p in ps]
    assert any(r.status is RunStatus.DIVERGED for r in singles)
    for run, single in zip(many, singles):
        _same(run, single)


def test_failed_statics_is_that_run_s_error_and_the_others_run():
    ps = [lumped.parameters(load_mass=m) for m in MASSES[:3]]
    ps[1] = ps[1].copy()
    ps[1][:] = np.nan  # no equilibrium
    many = integrate_many(lumped, ps, 1e-3, 1e-3, [0.2] * 3)
    assert isinstance(many[1], NumericalFailure)
    with pytest.raises(NumericalFailure):
        integrate(lumped, ps[1], 1e-3, 1e-3, 0.2)
    _same(many[0], integrate(lumped, ps[0], 1e-3, 1e-3, 0.2))
    _same(many[2], integrate(lumped, ps[2], 1e-3, 1e-3, 0.2))


def test_a_group_past_its_time_limit_stops_as_timed_out():
    ps = [lumped.parameters(load_mass=m) for m in MASSES[:2]]
    many = integrate_many(lumped, ps, 1e-3, 1e-3, [2.0, 2.0], timeout=0.0)
    for run in many:
        assert run.status is RunStatus.TIMED_OUT
        assert "per-run time limit at t = 0.250 s" in run.failure  # after the first block
        assert run.t[-1] == pytest.approx(0.25)
