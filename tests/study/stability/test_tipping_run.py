"""A run that tips: 5000 kg on the outrigger example, the boom raised at 90° slewing (the side) — the base tips.

At 90° and the telescope at 1.42 m the static tipping load is below 5000 kg once
the lifting phase raises the boom; the engine's watch stops the run at the
first sample on fewer than three pads with the margin below 1 (docs/stability.md).
"""

from __future__ import annotations

import csv
import json
import re

import numpy as np
import pytest

from cranegen import cli

OUTRIGGERS = "examples/models/paper-crane-outriggers.toml"


@pytest.fixture(scope="module")
def tipped(tmp_path_factory):
    from cranegen.packages import resolve
    from cranegen.study.cycle.machine import Machine
    from cranegen.study.cycle.scenario import default_scenario

    tmp = tmp_path_factory.mktemp("tipped")
    machine = Machine.load(resolve(OUTRIGGERS, None, log=lambda text: None))
    sc = default_scenario(machine).with_changes({"strokes": {"d1_column_deg": [90.0, 180.0]},
                                                 "load": {"mass_kg": 5000.0}})
    (tmp / "tip.toml").write_text(sc.to_toml())
    out = tmp / "run"
    code = cli.main(["simulate", "lumped", "--model", OUTRIGGERS, "--scenario", str(tmp / "tip.toml"),
                     "-o", str(out), "-q"])
    return code, out, sc


def test_a_run_that_tips_stops_as_tipped_with_a_one_line_diagnosis(tipped, capsys):
    code, out, sc = tipped
    assert code == 3  # a numerical stop, as a diverged run
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "tipped" and not summary["complete"]
    text = summary["failure"]
    assert "\n" not in text
    m = re.fullmatch(r"the base tipped: pads (\S+(?:, \S+)*) lifted, (\d) in contact, margin (\d\.\d{4}) < 1 "
                     r"about (\S+)-(\S+) at t = (\d+\.\d{3}) s", text)
    assert m, text
    lifted, contacts, margin, t_stop = m.group(1).split(", "), int(m.group(2)), float(m.group(3)), float(m.group(6))
    assert contacts < 3 and margin < 1 and len(lifted) == 4 - contacts
    assert 0 < t_stop < sc.t_end


def test_what_was_written_before_the_tip_is_kept(tipped):
    """The time series runs up to the tipping sample, every earlier one standing (three pads or μ ≥ 1)."""
    from cranegen.study.cycle.stability import margins

    code, out, sc = tipped
    summary = json.loads((out / "summary.json").read_text())
    with (out / "timeseries.csv").open() as fh:
        header = next(csv.reader(fh))
    cols = [h.split(" [")[0] for h in header]
    rows = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1)
    t = rows[:, cols.index("t")]
    assert abs(t[-1] - summary["simulated_s"]) < 1e-9 and t[-1] < sc.t_end
    assert len(t) == round(t[-1] / sc.record_interval) + 1  # every sample from 0 to the stop
    npz = np.load(out / "timeseries.npz", allow_pickle=False)
    assert npz["data"].shape == rows.shape  # both files hold the same samples
    outputs = [c for c in cols if c.startswith(("pad_", "support_", "machine_weight_", "rope_"))]
    mu = margins(outputs, rows[:, [cols.index(c) for c in outputs]])
    bad = (mu["contacts"] < 3) & (mu["margin"] < 1.0)
    assert bad[-1] and not bad[:-1].any()  # it stopped at the first sample that tipped, nothing lost before it
    assert summary["stability"]["margin_min"] < 1.0 and summary["stability"]["pads_in_contact_min"] < 3
