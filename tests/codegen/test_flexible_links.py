"""A link in rigid finite elements is the rigid link when its springs do not bend (two derivations agree).

The cantilever of ``examples/models/cantilever.toml`` is derived rigid (no
``segments``) and in four parts.  With every spring angle zero, the mass
matrix entry of the root rotation of the flexible beam equals the rigid
beam's (the elements are the rigid prism cut in pieces: same mass, same
moment about the root); gravity's generalized force on the root is the same;
the whole mass matrix is symmetric positive definite at bent states; and the
only elastic terms are the springs ``−k_bend q_k`` on their own rows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import sympy as sp

from cranegen.codegen.derive import derive
from cranegen.model.file.reader import read_model_file
from derivation_cases import _evaluator

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "examples" / "models" / "cantilever.toml"


def _derive(tmp_path, segments: str, name: str):
    text = EXAMPLE.read_text()
    assert text.count("segments = 8\n") == 1
    path = tmp_path / name
    path.write_text(text.replace("segments = 8\n", segments))
    return derive(read_model_file(path).model("tip"))


def _eval(d, q: dict):
    """``(M, Q)`` of derivation ``d`` at coordinates ``q`` (by name), at rest, at the parameter defaults."""
    x = np.array([q[c] for c in d.model.coordinates])
    p = np.array([par.default for par in d.model.parameters])
    M, Q = _evaluator(d, d.M, d.Q)(x, np.zeros_like(x), p)
    return M, Q.ravel()


def test_unbent_elements_are_the_rigid_link(tmp_path):
    rigid = _derive(tmp_path, "", "rigid.toml")
    flex = _derive(tmp_path, "segments = 4\n", "flex.toml")
    root = 0.3  # rad: any root angle; the tip mass hangs from the tip in both
    zero = {c: 0.0 for c in flex.model.coordinates if c.startswith("beam_bend")}
    load = {"load_x": 2.0, "load_y": 0.1, "load_z": -1.2}
    ir, jf = rigid.model.coordinates.index("root"), flex.model.coordinates.index("root")
    M_r, Q_r = _eval(rigid, {"root": root, **load})
    M_f, Q_f = _eval(flex, {"root": root, **zero, **load})
    assert M_r[ir, ir] > 0 and abs(M_f[jf, jf] - M_r[ir, ir]) <= 1e-12 * M_r[ir, ir]
    assert abs(Q_f[jf] - Q_r[ir]) <= 1e-10 * abs(Q_r[ir])


def test_mass_matrix_spd_and_springs_on_their_rows(tmp_path):
    flex = _derive(tmp_path, "segments = 4\n", "flex.toml")
    coords = flex.model.coordinates
    rng = np.random.default_rng(7)
    for _ in range(5):
        M, _Q = _eval(flex, {c: float(rng.uniform(-0.2, 0.2)) for c in coords})
        assert np.allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
        assert np.linalg.eigvalsh(M).min() > 0
    k = flex.sym.by_name["beam_k_bend"]
    for i, c in enumerate(coords):
        want = -flex.sym.by_name[c] if c.startswith("beam_bend") else 0
        assert sp.diff(flex.Q[i], k) == want
