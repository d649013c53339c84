"""Model files: the paper's crane as a TOML file, read into the same model as before."""

from __future__ import annotations

import pytest

from cranegen.spec.crane import build_model as code_model
from cranegen.spec.model_file import read_model_file


@pytest.mark.parametrize("variant", ["lumped", "sphere", "box"])
def test_paper_crane_file_equals_the_model_in_code(variant):
    """Every field, with the same types (ints stay ints): the generated code cannot differ."""
    from_file = read_model_file().model(variant)
    assert from_file == code_model(variant)
    assert repr(from_file) == repr(code_model(variant))
