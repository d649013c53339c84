"""The rigid-finite-element cantilever against Euler–Bernoulli: tip deflection and two bending frequencies.

The case is ``examples/models/cantilever.toml``: the paper's boom-1 section
(steel RHS 360 × 280 × 6, E = 210 GPa, ρ = 7850 kg/m³), L = 2.45 m, clamped,
bending in its plane (about the section's v axis, second moment
``J_u = ∫u² dA``).  For each number of parts ``n`` the file is built with
``segments = n`` through the ordinary pipeline (model file → SymPy → CasADi
→ C) and measured with the generated functions alone:

* **tip deflection** under a tip load ``P``: the engine's statics with the tip
  mass ``m`` and ``2m`` (the difference removes the beam's own weight),
  ``P = m g``; the tip's height from the solved element angles by the planar
  chain ``z_tip = Σ_k ℓ_k sin Θ_k`` (``Θ_k`` the angle of element ``k``, the sum
  of the spring rotations before it).  Euler–Bernoulli: ``δ = PL³/(3EJ)``;
  the division of :mod:`cranegen.model.flexible` gives exactly
  ``δ_n = δ (1 − 1/(4n²))``.
* **first two bending frequencies** at zero gravity, the tip mass hanging
  slack: ``K φ = ω² M φ`` over the spring coordinates, ``M`` the generated
  mass matrix, ``K = −∂Q/∂q`` of the generated applied forces (central
  differences; ``Q`` is linear in the spring angles).  Euler–Bernoulli:
  ``ω_i = (β_i L)² √(EJ/(ρAL⁴))``, ``β₁L = 1.8751041``, ``β₂L = 4.6940911``.
  Euler–Bernoulli has no rotary inertia of the section; the elements do
  (``ρ ℓ J_u`` in each element's moment about v).  The ``slender`` rows set
  that term to zero at run time (``<element>_I_v = m ℓ²/12``), which is the
  beam Euler and Bernoulli describe; the ``as shipped`` rows keep it.

``python benchmarks/cantilever.py`` prints the table of docs/flexible-booms.md
and writes ``bench/cantilever.json``.
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import cranegen  # noqa: E402
from cranegen.engine.statics import solve_statics  # noqa: E402
from cranegen.model import flexible, sections  # noqa: E402

EXAMPLE = ROOT / "examples" / "models" / "cantilever.toml"
# the example's numbers (the test reads the file back and checks they agree)
L, E, RHO = 2.45, 2.1e11, sections.STEEL_DENSITY
SECTION = sections.rhs(0.360, 0.280, 0.006)
BETA_L = (1.8751040687, 4.6940911330)  # roots of cos βL cosh βL = -1
TIP_MASS = 1000.0  # kg: the load of the deflection measurement (and twice it)
G = 9.81
PARTS = (1, 2, 4, 8, 16)


def euler_bernoulli() -> dict:
    """Reference values: tip deflection per newton (m/N) and the first two circular frequencies (rad/s)."""
    EJ = E * SECTION.J_u
    w = [b**2 * math.sqrt(EJ / (RHO * SECTION.area * L**4)) for b in BETA_L]
    return {"deflection_per_N": L**3 / (3 * EJ), "omega": w}


def model_file(n: int, folder: Path) -> Path:
    """The example with ``segments = n``, written into ``folder``."""
    text = EXAMPLE.read_text()
    assert text.count("segments = 8") == 1
    path = folder / f"cantilever-{n}.toml"
    path.write_text(text.replace("segments = 8", f"segments = {n}"))
    return path


def tip_height(module, q: np.ndarray, n: int) -> float:
    """World z of the tip (m) from the root and spring angles: the planar chain of the elements."""
    names = list(module.COORDINATES)
    angle, z = q[names.index("root")], 0.0
    for k, length in enumerate(flexible.Division(L, n).lengths):
        if k:
            angle += q[names.index(f"beam_bend{k}")]
        z += length * math.sin(angle)
    return z


def slender_overrides(n: int) -> dict:
    """Parameter values that drop the section's rotary inertia ρ ℓ J_u from every element's moment about v."""
    return {f"{flexible.element_name('beam', k)}_I_v": RHO * SECTION.area * length * length**2 / 12.0
            for k, length in enumerate(flexible.Division(L, n).lengths)}


def deflection(module, n: int) -> float:
    """Tip deflection (m) under the tip load ``TIP_MASS · g`` from two statics solves."""
    heights = []
    for m in (TIP_MASS, 2 * TIP_MASS):
        res = solve_statics(module, module.parameters(load_mass=m, gravity=G))
        heights.append(tip_height(module, res.q, n))
    return heights[0] - heights[1]


def frequencies(module, n: int, slender: bool) -> np.ndarray:
    """Circular frequencies (rad/s) of the bending modes, ascending, at zero gravity."""
    p = module.parameters(gravity=0.0, **(slender_overrides(n) if slender else {}))
    names = list(module.COORDINATES)
    q = np.array(module.INITIAL_GUESS, dtype=float)
    q[names.index("load_z")] = -0.9  # the rope (1 m) hangs slack: the tip mass is not attached
    idx = [names.index(f"beam_bend{k}") for k in range(1, n + 1)]
    M = np.asarray(module.mass_matrix(q, p))[np.ix_(idx, idx)]
    K = np.zeros((n, n))
    h = 1e-6
    qd = np.zeros_like(q)
    for c, i in enumerate(idx):
        up, dn = q.copy(), q.copy()
        up[i] += h
        dn[i] -= h
        dQ = (np.asarray(module.coriolis(up, qd, p)[1]).ravel() - np.asarray(module.coriolis(dn, qd, p)[1]).ravel())
        K[:, c] = -dQ[idx] / (2 * h)
    C = np.linalg.cholesky(M)
    Ci = np.linalg.inv(C)
    lam = np.linalg.eigvalsh(Ci @ K @ Ci.T)
    return np.sqrt(np.sort(lam))


def measure(n: int, folder: Path) -> dict:
    """One row of the table for ``n`` parts."""
    pkg = cranegen.load(model_file(n, folder))
    module = pkg.tip
    ref = euler_bernoulli()
    P = TIP_MASS * G
    row = {"n": n, "deflection": deflection(module, n), "deflection_EB": P * ref["deflection_per_N"]}
    for label, slender in (("slender", True), ("shipped", False)):
        w = frequencies(module, n, slender)
        row[f"omega_{label}"] = [float(x) for x in w[:2]]
    row["omega_EB"] = ref["omega"]
    row["omega_max_shipped"] = float(frequencies(module, n, False)[-1])
    return row


def _pct(x: float, ref: float) -> str:
    return f"{(x / ref - 1) * 100:+.3f} %"


def table(rows: list[dict]) -> str:
    """The markdown table of docs/flexible-booms.md."""
    out = ["| n | tip deflection (mm) | vs EB | 1 − 1/(4n²) − 1 | f₁ slender (Hz) | vs EB | f₂ slender (Hz) | vs EB "
           "| f₁ as shipped | vs EB | f₂ as shipped | vs EB | highest ω (rad/s) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        w_eb = r["omega_EB"]
        ws, wr = r["omega_slender"], r["omega_shipped"]
        f = [x / (2 * math.pi) for x in ws + wr]
        cells = [str(r["n"]), f"{r['deflection'] * 1e3:.5f}", _pct(r["deflection"], r["deflection_EB"]),
                 f"{-100 / (4 * r['n'] ** 2):+.3f} %", f"{f[0]:.2f}", _pct(ws[0], w_eb[0])]
        cells += [f"{f[1]:.2f}", _pct(ws[1], w_eb[1])] if len(ws) > 1 else ["–", "–"]
        cells += [f"{f[len(ws)]:.2f}", _pct(wr[0], w_eb[0])]
        cells += [f"{f[len(ws) + 1]:.2f}", _pct(wr[1], w_eb[1])] if len(wr) > 1 else ["–", "–"]
        cells.append(f"{r['omega_max_shipped']:.0f}")
        out.append("| " + " | ".join(cells) + " |")
    ref = rows[0]
    out.append(f"\nEuler–Bernoulli: δ = {ref['deflection_EB'] * 1e3:.5f} mm under P = {TIP_MASS * G:g} N, "
               f"f₁ = {ref['omega_EB'][0] / (2 * math.pi):.2f} Hz, f₂ = {ref['omega_EB'][1] / (2 * math.pi):.2f} Hz")
    return "\n".join(out)


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        rows = [measure(n, Path(tmp)) for n in PARTS]
    print(table(rows))
    out = ROOT / "bench"
    out.mkdir(exist_ok=True)
    (out / "cantilever.json").write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
