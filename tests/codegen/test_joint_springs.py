"""Joint spring-dampers in the derivation: the generalized force, the stored energy and the dissipation.

The cantilever of ``examples/models/cantilever.toml`` (in one part: one
bending spring of its own) is derived with and without one more
spring-damper on its bending angle (offset and preload given); the
difference of the two derivations is the element alone and must be
``Q = F0 − k (q − q0) − c q̇``, ``V = ½ k (q − q0)² − F0 (q − q0)``, ``P = c q̇²``
— and ``Q = −∂V/∂q − c q̇`` ties it to the energy balance of the audits.
A model without springs derives exactly as before (no term at all).
"""

from __future__ import annotations

from pathlib import Path

import sympy as sp

from cranegen.codegen.derive import derive
from cranegen.model.file.reader import read_model_file
REPO = Path(__file__).resolve().parents[2]
ONE_PART = REPO / "examples" / "models" / "cantilever.toml"
SPRING = """
[[springs]]
name = "extra"
coordinate = "beam_bend1"
stiffness = "k_extra"
damping = "c_extra"
offset = "k_extra/c_extra*1e-9"
preload = 150.0
"""
PARAMS = 'k_extra = { default = 2.0e4, unit = "N*m/rad" }\nc_extra = { default = 50.0, unit = "N*m*s/rad" }\n'


def _texts() -> tuple[str, str]:
    text = ONE_PART.read_text()
    assert text.count("segments = 8") == 1 and text.count("[points]") == 1 and text.count("beam = ") == 1
    plain = text.replace("segments = 8", "segments = 1")
    sprung = plain.replace("[points]", SPRING + "\n[points]").replace("beam = ", PARAMS + "beam = ")
    return plain, sprung


def _derive(tmp_path, text, name):
    path = tmp_path / name
    path.write_text(text)
    return derive(read_model_file(path).model("tip"))


def test_spring_force_energy_and_power(tmp_path):
    plain_text, sprung_text = _texts()
    plain = _derive(tmp_path, plain_text, "plain.toml")
    sprung = _derive(tmp_path, sprung_text, "sprung.toml")
    s = sprung.sym.by_name
    q, qd, k, c = s["beam_bend1"], s["beam_bend1_dot"], s["k_extra"], s["c_extra"]
    q0, F0 = k / c * sp.Float(1e-9), sp.Rational(150)
    i = sprung.model.coordinates.index("beam_bend1")
    assert sp.simplify(sprung.Q[i] - plain.Q[i] - (F0 - k * (q - q0) - c * qd)) == 0
    for j in range(sprung.n):  # the other rows are untouched
        if j != i:
            assert sp.simplify(sprung.Q[j] - plain.Q[j]) == 0
    # the segment's own spring is there in both: the bending row has -k_bend q - c_bend q_dot, no other row
    kb, cb = s["beam_k_bend"], s["beam_c_bend"]
    assert [sp.diff(plain.Q[j], kb) for j in range(plain.n)] == [-q if j == i else 0 for j in range(plain.n)]
    assert [sp.diff(plain.Q[j], cb) for j in range(plain.n)] == [-qd if j == i else 0 for j in range(plain.n)]
    V = sprung.potential_elastic - plain.potential_elastic
    assert sp.simplify(V - (k * (q - q0) ** 2 / 2 - F0 * (q - q0))) == 0
    assert sp.simplify(sprung.dissipated_power - plain.dissipated_power - c * qd**2) == 0
    assert sp.simplify(-sp.diff(V, q) - c * qd - (sprung.Q[i] - plain.Q[i])) == 0
    # statics: the spring without its damper (the residual is [Q_static − Cᵀλ; Φ(q, 0)], the springs leave Φ)
    assert sp.simplify(sprung.Q_static[i] - plain.Q_static[i] - (F0 - k * (q - q0))) == 0
