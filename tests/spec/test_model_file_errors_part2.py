"""More bad model files (issue 20): one line naming the file, the field and what is allowed; exit code 2.

The cases are small edits of the one-link machine of ``docs/model-format.md``
(:mod:`test_model_file_errors` holds it and the helpers), read through the
real command line, ``cranegen describe VARIANT --model FILE``.
"""

from __future__ import annotations

import pytest
from test_model_file_errors import ARM, _check_one_line, before, describe, edit, good_model

G = good_model()
TWO = before(G, "[points]\n", ARM)  # link, then arm on the link's tip

CASES = {
    # the allowed parents are the bodies listed before this one (a parent must come first)
    "unknown parent of the first body names no later body": (
        edit(TWO, ('parent = "world"', 'parent = "post"')),
        "bodies[0].parent", ["unknown parent 'post' (allowed: world)"]),
    "unknown parent of the second body names the first": (
        edit(TWO, ('parent = "link"', 'parent = "lnk"')),
        "bodies[1].parent", ["unknown parent 'lnk'; did you mean 'link'? (allowed: world, link)"]),
    # -- products of inertia
    "impossible product of inertia": (  # eigenvalues of [[10, 40], [40, 20]] go negative
        edit(TWO, ("principal = [0.1, 4.0, 4.0] }", "principal = [10, 20, 25], products = [40.0, 0, 0] }")),
        "bodies[1].inertia.products", ["not a physical inertia", "principal moments are >= 0"]),
    "products breaking the triangle inequality": (  # positive definite, but 1.991 > 0.909 + 1
        edit(TWO, ("principal = [0.1, 4.0, 4.0] }", "principal = [1.0, 1.0, 1.9], products = [0, 0.3, 0] }")),
        "bodies[1].inertia.products", ["principal moments [0.909167, 1.0, 1.99083]", "no more than the sum"]),
    "products with an undefined parameter": (
        edit(TWO, ("principal = [0.1, 4.0, 4.0] }", 'principal = [0.1, 4.0, 4.0], products = ["arm_Ixy", 0, 0] }')),
        "bodies[1].inertia.products[0]", ["undefined parameter 'arm_Ixy'"]),
    "products not three": (
        edit(TWO, ("principal = [0.1, 4.0, 4.0] }", "principal = [0.1, 4.0, 4.0], products = [0, 0] }")),
        "bodies[1].inertia.products", ["expected 3 entries, got 2"]),
}


@pytest.mark.parametrize("text, field, fragments", list(CASES.values()), ids=list(CASES))
def test_bad_model_file(tmp_path, capsys, text, field, fragments):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, err = describe(capsys, path)
    assert code == 2, f"exit code {code}, expected 2; stderr:\n{err}"
    _check_one_line(err, path, field, fragments)
