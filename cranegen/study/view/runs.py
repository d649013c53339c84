"""A run folder read back: its time series and its summary, as written by :mod:`cranegen.study.cycle.results`.

What a picture of a run needs is in two files of its folder:
``timeseries.npz`` (``data``, ``names``, ``units``; the CSV beside it holds
the same numbers) and ``summary.json`` (the variant, the mass, the
scenario, whose ``[cycle]`` gives the phase windows).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import UserError


@dataclass
class RunFiles:
    """One run folder's time series and summary."""

    folder: Path
    names: list[str]
    units: list[str]
    data: np.ndarray
    summary: dict

    @property
    def variant(self) -> str:
        return str(self.summary["variant"])

    @property
    def label(self) -> str:
        """How a legend names the run: variant and mass, and the folder when that is all one knows."""
        mass = self.summary.get("mass_kg")
        return f"{self.variant} {mass:g} kg" if isinstance(mass, (int, float)) else self.folder.name

    @property
    def t(self) -> np.ndarray:
        return self.data[:, 0]

    def has(self, name: str) -> bool:
        return name in self.names

    def column(self, name: str) -> np.ndarray:
        """One column by name (a UserError lists a few of the recorded ones)."""
        if name not in self.names:
            import difflib

            close = difflib.get_close_matches(name, self.names, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise UserError(f"{self.folder}: no signal {name!r} in timeseries.npz{hint} "
                            f"(recorded: {len(self.names)} columns, listed in docs/outputs.md)")
        return self.data[:, self.names.index(name)]

    def unit(self, name: str) -> str:
        return self.units[self.names.index(name)]

    def coordinates(self, names: list[str]) -> np.ndarray:
        """The recorded coordinates in the order ``names``, ``(samples, len(names))``."""
        missing = [n for n in names if n not in self.names]
        if missing:
            raise UserError(f"{self.folder}: the time series lacks the coordinates {', '.join(missing)} of the "
                            f"model it is drawn with (a run of another model? give its --model/--generated)")
        return np.column_stack([self.column(n) for n in names])

    def phase_windows(self) -> list[tuple[str, float, float]]:
        """The scenario's phase windows ``(name, start, end)`` in s, in the order of the cycle."""
        cycle = (self.summary.get("scenario") or {}).get("cycle", {})
        windows = [(name, float(v[0]), float(v[1])) for name, v in cycle.items()
                   if isinstance(v, list) and len(v) == 2]
        return sorted(windows, key=lambda w: w[1])


def phase_at(windows: list[tuple[str, float, float]], t: float) -> str:
    """The phase ``t`` falls in, ``"rest"`` between phases and after the last."""
    for name, a, b in windows:
        if a <= t < b:
            return name
    return "rest"


def read_run(folder: str | Path) -> RunFiles:
    """A run folder (``cranegen simulate -o DIR``, a report's ``runs/<case>``); a UserError says what is missing."""
    folder = Path(folder)
    npz, summary = folder / "timeseries.npz", folder / "summary.json"
    if not folder.is_dir():
        raise UserError(f"run folder {str(folder)!r} does not exist (a folder written by `cranegen simulate -o DIR` "
                        f"or a report's runs/<case>)")
    for f in (npz, summary):
        if not f.is_file():
            raise UserError(f"{folder}: no {f.name} (a run folder holds timeseries.npz and summary.json, "
                            f"as `cranegen simulate -o DIR` writes them)")
    try:
        with np.load(npz, allow_pickle=False) as z:
            data, names, units = z["data"], [str(n) for n in z["names"]], [str(u) for u in z["units"]]
        meta = json.loads(summary.read_text())
    except (OSError, ValueError, KeyError) as err:
        raise UserError(f"{folder}: cannot read its run files ({err})") from None
    if "variant" not in meta:
        raise UserError(f"{summary}: no 'variant' (not a run's summary.json)")
    return RunFiles(folder, names, units, np.asarray(data, dtype=float), meta)
