"""The batched block (generated ``<variant>_batch.c``): every lane equals a single run bit for bit."""

import numpy as np
import pytest

from cranegen.engine import Grid, RunStatus, Stop, run, run_many
from cranegen.engine.batched import batch_lanes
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
    many = run_many(module, ps, [Grid(step, 1e-3, t_end) for t_end in t_ends])
    for p, t_end, one in zip(ps, t_ends, many):
        _same(one, run(module, p, Grid(step, 1e-3, t_end)))
        assert one.complete and one.extra["lanes"] == 4


def test_diverged_lanes_stop_where_their_single_runs_stop():
    # a residual bound so tight that the runs fail at different moments while the others go on
    ps = [lumped.parameters(load_mass=m) for m in MASSES]
    bound = 2e-13
    many = run_many(lumped, ps, [Grid(1e-3, 1e-3, 0.5)] * len(ps), Stop(max_residual=bound))
    singles = [run(lumped, p, Grid(1e-3, 1e-3, 0.5), Stop(max_residual=bound)) for p in ps]
    assert any(r.status is RunStatus.DIVERGED for r in singles)
    for one, single in zip(many, singles):
        _same(one, single)


def test_failed_statics_is_that_run_s_error_and_the_others_run():
    ps = [lumped.parameters(load_mass=m) for m in MASSES[:3]]
    ps[1] = ps[1].copy()
    ps[1][:] = np.nan  # no equilibrium
    grid = Grid(1e-3, 1e-3, 0.2)
    many = run_many(lumped, ps, [grid] * 3)
    assert isinstance(many[1], NumericalFailure)
    with pytest.raises(NumericalFailure):
        run(lumped, ps[1], grid)
    _same(many[0], run(lumped, ps[0], grid))
    _same(many[2], run(lumped, ps[2], grid))


def test_a_group_past_its_time_limit_stops_as_timed_out():
    ps = [lumped.parameters(load_mass=m) for m in MASSES[:2]]
    many = run_many(lumped, ps, [Grid(1e-3, 1e-3, 2.0)] * 2, Stop(timeout=0.0))
    for one in many:
        assert one.status is RunStatus.TIMED_OUT
        assert "per-run time limit at t = 0.250 s" in one.failure  # after the first block
        assert one.t[-1] == pytest.approx(0.25)
