"""The hang depth and the lengths that follow it: the sphere's rope and the box's slings.

The calibrated crane has a parameter ``hang_depth`` D (m), the depth of the
lumped mass below the hook, and a parameter ``hang_offset`` h (-) on each
rigid load that says how the rigid loads hang against it (docs/model-form.md):
the load's centre hangs ``D + h·r`` below the hook, ``r`` its half height
(the sphere's radius R, half the box's height c/2).  ``h = 0`` hangs the
centres equally deep; ``h = 1`` puts the load's top (the sphere's pole where
its rope is tied, the centre of the box's top face) where the lumped mass is;
``h = -1`` puts its lowest point there.  The sphere's rope takes its length
``D + (h − 1)·R`` from them in the model itself, but the box's sling length
stays a parameter of its own, whose default is the reach to a top corner at
the calibrated depth (docs/model.md, "Hang depth and the column mount": a
square root is kept out of the model file).  A study that changes D, h or the
box's sizes changes the slings with them; these are the formulas it uses.
"""

from __future__ import annotations

import math

BOX_SIZES = ("box_size_x", "box_size_y", "box_size_z")


def sling_reach(depth: float, a: float, b: float, c: float, offset: float = 0.0) -> float:
    """Length (m) of a sling from the hook to a top corner of an a × b × c box (m) whose centre hangs
    ``depth + offset·c/2`` (m) below the hook: ``ℓ = √((D + (h − 1)·c/2)² + (a/2)² + (b/2)²)``."""
    return math.sqrt((depth + (offset - 1.0) * c / 2) ** 2 + (a / 2) ** 2 + (b / 2) ** 2)


def scaled_sling_length(values: dict, nominal: dict) -> float:
    """The box's sling length (m) at the depth, offset and box sizes of ``values`` (those it lacks:
    ``nominal``'s): ``nominal["sling_length"] · ℓ(D, h) / ℓ(D₀, h₀)`` with ℓ = :func:`sling_reach`, so
    that the nominal values give the model's own length exactly (it is rounded in the model file)."""
    get = lambda n: values.get(n, nominal[n])  # noqa: E731
    offset = lambda source: source.get("hang_offset", nominal.get("hang_offset", 0.0))  # noqa: E731
    ratio = (sling_reach(get("hang_depth"), *map(get, BOX_SIZES), offset(values))
             / sling_reach(nominal["hang_depth"], *(nominal[n] for n in BOX_SIZES), offset(nominal)))
    return nominal["sling_length"] * ratio


def with_slings(names, nominal: dict, parameters: dict | None) -> dict | None:
    """``parameters`` (SI overrides of a run) with the box's sling length following a changed ``hang_depth``
    or ``hang_offset``.

    ``names``: the model's parameter names; ``nominal``: their values without
    the overrides.  The slings are scaled by ``ℓ(D, h) / ℓ(D₀, h₀)``
    (:func:`scaled_sling_length`).  A ``sling_length`` given in
    ``parameters`` is kept; a model without slings, or overrides that change
    neither the depth nor the offset, come back unchanged.
    """
    if not parameters or not {"hang_depth", "hang_offset"} & set(parameters) or "sling_length" in parameters \
            or not {"sling_length", "hang_depth", *BOX_SIZES} <= set(names):
        return parameters
    return {**parameters, "sling_length": scaled_sling_length(parameters, nominal)}
