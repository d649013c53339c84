"""The results folder of a sweep: part files as results arrive, ``runs.parquet`` and ``runs.csv`` from them.

Layout of ``DIR``::

    parts/part-*.parquet     rows as they arrived, one file per finished batch (append-only)
    runs.parquet, runs.csv   every run once, in the sweep's order (rebuilt from parts/)
    sweep.json               the sweep file and the generated models the rows belong to
    timeseries/<run_id>.npz  one file per run, with --keep-timeseries

Every file is written to a temporary name and renamed (:func:`cranegen.files.write_atomic`),
so a crash leaves whole files only.  The part files are the record: a
consolidation reads them all, keeps each ``run_id`` once, writes the two
tables, and replaces the parts it read by one merged part (written before
the others are removed, so a crash in between leaves duplicates, which the
next consolidation drops, never a gap).  A lock on ``DIR`` keeps a second
sweep from writing into it at the same time.
"""

from __future__ import annotations

import io
import json
import math
import os
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from ... import __version__
from ...errors import UserError
from ...files import write_atomic, write_json, writable_dir
from .plan import SweepPlan
from .worker import place_columns, result_columns

try:
    import fcntl
except ImportError:  # pragma: no cover - not on Linux/macOS: no lock
    fcntl = None

def read_rows(folder: str | Path) -> dict[str, dict]:
    """``run_id`` -> row of a sweep folder's consolidated ``runs.parquet`` (empty if it has none yet).

    The one reader the studies built on sweeps (robustness, sensitivity, model-form) take their rows from.
    """
    path = Path(folder) / "runs.parquet"
    return {r["run_id"]: r for r in pq.read_table(path).to_pylist()} if path.is_file() else {}


def indicator_value(row: dict | None, key: str, phase: str) -> float:
    """The indicator column ``<key>_<phase>`` of a run's row (J), NaN where the run has no row, did not
    end ``ok`` or has no value for that phase (it stopped before)."""
    if row is None or row.get("status") != "ok" or row.get(f"{key}_{phase}") is None:
        return math.nan
    return float(row[f"{key}_{phase}"])


_ARROW_TYPES = {"parameter": pa.float64(), "load_mass": pa.float64(), "duration": pa.float64(),
                "step": pa.float64(), "law": pa.string(), "window": pa.list_(pa.float64()),
                "stroke": pa.list_(pa.float64())}


def row_schema(plan: SweepPlan) -> pa.Schema:
    """Columns of a row: identity, then the varied values under their names, then the results."""
    fields = [pa.field("run_id", pa.string()), pa.field("status", pa.string()), pa.field("message", pa.string()),
              pa.field("variant", pa.string())]
    fields += [pa.field(q.name, _ARROW_TYPES[q.kind]) for q in plan.quantities]
    fields += [pa.field(c, pa.float64()) for c in result_columns(plan.base.machine)]
    host, worker, started, ended = place_columns()
    fields += [pa.field(host, pa.string()), pa.field(worker, pa.string()),
               pa.field(started, pa.timestamp("ms", tz="UTC")), pa.field(ended, pa.timestamp("ms", tz="UTC"))]
    return pa.schema(fields)


#: a row with this status is kept but is not a result: a later sweep into the folder runs it again
RETRY_STATUS = "timeout"


class ResultStore:
    """The results folder of one sweep command (use as a context manager: it holds the folder's lock)."""

    def __init__(self, out: str | Path, plan: SweepPlan):
        self.out = writable_dir(Path(out), "-o/--out")
        self.parts = self.out / "parts"
        self.plan = plan
        self.schema = row_schema(plan)
        self._order = {r.run_id: i for i, r in enumerate(plan.runs)}
        self._lock = None
        self._seq = 0

    # -- the folder ----------------------------------------------------------------
    def __enter__(self) -> "ResultStore":
        self.parts.mkdir(exist_ok=True)
        if fcntl is not None:
            self._lock = open(self.out / ".sweep.lock", "a+")
            try:
                fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                self._lock.close()
                self._lock = None
                raise UserError(f"-o/--out {str(self.out)!r} is in use by another sweep; wait for it to end or "
                                f"choose another folder") from None
        self._check_models()
        return self

    def __exit__(self, *exc) -> None:
        if self._lock is not None:
            self._lock.close()  # releases the lock
            self._lock = None

    def _check_models(self) -> None:
        """Refuse to mix rows of two different generated models in one folder (run_id does not hold the model)."""
        manifest = self.out / "sweep.json"
        machine = self.plan.base.machine
        models = {v: machine.module(v).MODEL_FINGERPRINT for v in self.plan.variants}
        old = {}
        if manifest.exists():
            try:
                old = json.loads(manifest.read_text()).get("models", {})
            except (OSError, ValueError):
                old = {}
        for v, fp in models.items():
            if v in old and old[v] != fp:
                raise UserError(f"-o/--out {str(self.out)!r} holds {v} runs of another generated model (fingerprint "
                                f"{str(old[v])[:12]}, now {str(fp)[:12]}); write this sweep to a new folder")
        text = self.plan.path.read_text(encoding="utf-8") if self.plan.path.exists() else ""
        write_json(manifest, {"cranegen": __version__, "models": {**old, **models},
                              "sweep_file": str(self.plan.path), "sweep": text})

    # -- rows ------------------------------------------------------------------------
    def _part_files(self) -> list[Path]:
        return sorted(p for p in self.parts.glob("*.parquet") if not p.name.startswith("."))

    def append(self, rows: list[dict]) -> Path | None:
        """Write ``rows`` as one new part file (atomically); return its path."""
        if not rows:
            return None
        self._seq += 1
        table = pa.Table.from_pylist(rows, schema=self.schema)
        path = self.parts / f"part-{time.time_ns():020d}-{os.getpid()}-{self._seq:06d}.parquet"
        write_atomic(path, lambda tmp: pq.write_table(table, tmp))
        return path

    def _read(self, files: list[Path]) -> pa.Table | None:
        tables = []
        for f in files:
            try:
                tables.append(pq.read_table(f))
            except (OSError, pa.ArrowException) as err:  # not ours (we write atomically): say which
                raise UserError(f"{f}: not a readable parquet part file ({err}); move it out of {self.parts}") \
                    from None
        final = self.out / "runs.parquet"
        if final.exists() and not tables:  # parts/ removed by hand: the last consolidation still holds the rows
            tables.append(pq.read_table(final))
        if not tables:
            return None
        return pa.concat_tables(tables, promote_options="default")

    def done_ids(self) -> set[str]:
        """``run_id`` of every run with a row in the folder, except the timed-out ones (they run again)."""
        table = self._read(self._part_files())
        if table is None:
            return set()
        return {rid for rid, status in zip(table.column("run_id").to_pylist(), table.column("status").to_pylist())
                if status != RETRY_STATUS}

    def consolidate(self) -> pa.Table | None:
        """Rebuild ``runs.parquet`` and ``runs.csv``: every run once, this sweep's runs first, in its order."""
        files = self._part_files()
        table = self._read(files)
        if table is None:
            return None
        ids = table.column("run_id").to_pylist()
        statuses = table.column("status").to_pylist()
        first: dict[str, int] = {}
        for i, rid in enumerate(ids):  # the first row of a run, unless it timed out and a later one did not
            if rid not in first or (statuses[first[rid]] == RETRY_STATUS and statuses[i] != RETRY_STATUS):
                first[rid] = i
        late = len(self._order)
        keep = sorted(first.values(), key=lambda i: (self._order.get(ids[i], late), ids[i]))
        table = table.take(pa.array(keep, pa.int64()))
        names = [f.name for f in self.schema] + [n for n in table.column_names if n not in self.schema.names]
        table = _with_columns(table, names, self.schema)
        write_atomic(self.out / "runs.parquet", lambda tmp: pq.write_table(table, tmp))
        write_atomic(self.out / "runs.csv", _csv_bytes(table))
        if len(files) > 1:  # one merged part for the next time, then drop what it holds
            merged = self.parts / f"part-{time.time_ns():020d}-{os.getpid()}-merged.parquet"
            write_atomic(merged, lambda tmp: pq.write_table(table, tmp))
            for f in files:
                f.unlink(missing_ok=True)
        return table


def _with_columns(table: pa.Table, names: list[str], schema: pa.Schema) -> pa.Table:
    """``table`` with exactly the columns ``names`` in that order (missing ones null, typed by ``schema``)."""
    cols = []
    for n in names:
        if n in table.column_names:
            cols.append(table.column(n))
        else:
            cols.append(pa.nulls(table.num_rows, schema.field(n).type))
    return pa.table(cols, names=names)


def _csv_bytes(table: pa.Table) -> bytes:
    """CSV of ``table``; a pair (list column) becomes its JSON text, e.g. ``[0.0, 2.1]``."""
    cols = []
    for name in table.column_names:
        col = table.column(name)
        if pa.types.is_list(col.type):
            col = pa.array([None if v is None else json.dumps(v) for v in col.to_pylist()], pa.string())
        cols.append(col)
    buf = io.BytesIO()
    pacsv.write_csv(pa.table(cols, names=table.column_names), buf)
    return buf.getvalue()
