"""δ of the crane with flexible booms against the rigid crane, per load model, beside the load-model deviations.

For the paper's cycle (the default scenario, 1000 kg) this runs the six
cases ``cranegen simulate VARIANT`` on the built-in rigid crane and on
``examples/models/paper-crane-flexible.toml`` (each in a fresh process,
``--json``), then tabulates for every indicator of Tables 2–4 (E_max, Ē, Ê)
and every phase:

* ``flexible vs rigid``: eq. (7) with the flexible run as the variant and the
  rigid run of the same load as the reference,
  ``δX = (X_flexible − X_rigid)/X_flexible · 100 %``;
* ``load model``: eq. (7) of the rigid crane as in Tables 2–4, sphere and box
  against the lumped mass.

``python benchmarks/flexible_study.py`` prints the Markdown of
docs/flexible-booms.md and writes ``bench/flexible_study.json``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from cranegen.study.cycle.indicators import relative_deviation  # noqa: E402

FLEXIBLE = ROOT / "examples" / "models" / "paper-crane-flexible.toml"
VARIANTS = ("lumped", "sphere", "box")
INDICATORS = (("E_max", "Table 2, E_max"), ("E_mean", "Table 3, Ē"), ("E_dev", "Table 4, Ê"))


def run(variant: str, out: Path, model: Path | None) -> dict:
    """The ``--json`` result of one cycle."""
    cmd = [sys.executable, "-m", "cranegen", "simulate", variant, "--json", "-q", "-o", str(out)]
    if model is not None:
        cmd += ["--model", str(model)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=True, env=dict(os.environ), cwd=ROOT)
    return json.loads(res.stdout)


def study() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        rigid = {v: run(v, Path(tmp) / f"rigid-{v}", None) for v in VARIANTS}
        flex = {v: run(v, Path(tmp) / f"flex-{v}", FLEXIBLE) for v in VARIANTS}
    return {"rigid": rigid, "flexible": flex}


def _value(result: dict, phase: int, key: str) -> float:
    return next(p[key] for p in result["phases"] if p["phase"] == phase)


def tables(data: dict) -> str:
    rigid, flex = data["rigid"], data["flexible"]
    phases = [p["phase"] for p in rigid["lumped"]["phases"]]
    out = []
    for key, title in INDICATORS:
        out += [f"**{title}: δ in %**", "",
                "| comparison | " + " | ".join(f"phase {p}" for p in phases) + " |",
                "|---|" + "---|" * len(phases)]
        for v in VARIANTS:
            d = [relative_deviation(_value(flex[v], p, key), _value(rigid[v], p, key)) for p in phases]
            out.append(f"| flexible vs rigid, {v} | " + " | ".join(f"{x:+.2f}" for x in d) + " |")
        for v in VARIANTS[1:]:
            d = [relative_deviation(_value(rigid[v], p, key), _value(rigid["lumped"], p, key)) for p in phases]
            out.append(f"| load model: {v} vs lumped (rigid) | " + " | ".join(f"{x:+.2f}" for x in d) + " |")
        for v in VARIANTS[1:]:
            d = [relative_deviation(_value(flex[v], p, key), _value(flex["lumped"], p, key)) for p in phases]
            out.append(f"| load model: {v} vs lumped (flexible) | " + " | ".join(f"{x:+.2f}" for x in d) + " |")
        out.append("")
    audits = ["| crane | load | max abs Φ | energy balance (rel.) | dissipated (J) |", "|---|---|---|---|---|"]
    for crane, runs in (("rigid", rigid), ("flexible", flex)):
        for v in VARIANTS:
            a = runs[v]["audit"]
            audits.append(f"| {crane} | {v} | {a['max_constraint_residual']:.1e} | "
                          f"{a['energy_balance_relative']:.1e} | {a['dissipated_J']:.1f} |")
    return "\n".join(out + audits)


def main() -> None:
    data = study()
    print(tables(data))
    (ROOT / "bench").mkdir(exist_ok=True)
    (ROOT / "bench" / "flexible_study.json").write_text(json.dumps(data, indent=1) + "\n")


if __name__ == "__main__":
    main()
