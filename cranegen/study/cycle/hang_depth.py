"""The hang depth and the lengths that follow it: the box's slings.

The calibrated crane has a parameter ``hang_depth`` D (m): the ropes of the
lumped and sphere loads take their lengths from it in the model itself, but
the box's sling length stays a parameter of its own, whose default is the
reach to a top corner at the calibrated depth (docs/model.md, "Hang depth and
the column mount": a square root is kept out of the model file).  A study that
changes D changes the slings with it; these are the formulas it uses.
"""

from __future__ import annotations

import math

BOX_SIZES = ("box_size_x", "box_size_y", "box_size_z")


def sling_reach(depth: float, a: float, b: float, c: float) -> float:
    """Length (m) of a sling from the hook to a top corner of an a × b × c box (m) whose centre hangs
    ``depth`` (m) below the hook: ``ℓ = √((D − c/2)² + (a/2)² + (b/2)²)``."""
    return math.sqrt((depth - c / 2) ** 2 + (a / 2) ** 2 + (b / 2) ** 2)


def scaled_sling_length(values: dict, nominal: dict) -> float:
    """The box's sling length (m) at the depth and box sizes of ``values`` (those it lacks: ``nominal``'s):
    ``nominal["sling_length"] · ℓ(D) / ℓ(D₀)`` with ℓ = :func:`sling_reach`, so that the nominal depth and
    sizes give the model's own length exactly (it is rounded in the model file)."""
    get = lambda n: values.get(n, nominal[n])  # noqa: E731
    ratio = (sling_reach(get("hang_depth"), *map(get, BOX_SIZES))
             / sling_reach(nominal["hang_depth"], *(nominal[n] for n in BOX_SIZES)))
    return nominal["sling_length"] * ratio


def with_slings(names, nominal: dict, parameters: dict | None) -> dict | None:
    """``parameters`` (SI overrides of a run) with the box's sling length following a changed ``hang_depth``.

    ``names``: the model's parameter names; ``nominal``: their values without
    the overrides.  The slings are scaled by ``ℓ(D) / ℓ(D₀)``
    (:func:`scaled_sling_length`).  A ``sling_length`` given in
    ``parameters`` is kept; a model without slings, or overrides without a hang
    depth, come back unchanged.
    """
    if not parameters or "hang_depth" not in parameters or "sling_length" in parameters \
            or not {"sling_length", "hang_depth", *BOX_SIZES} <= set(names):
        return parameters
    return {**parameters, "sling_length": scaled_sling_length(parameters, nominal)}
