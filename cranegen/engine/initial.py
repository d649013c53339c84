"""A starting state other than rest: offsets and velocities of named coordinates, after the statics.

A run starts from the static equilibrium at rest, ``x₀ = [q_s; 0; 0; 0]``.  A
scenario's ``[initial]`` section moves some coordinates away from it,
``q₀ = q_s + Δq`` and ``q̇₀ = v`` (SI: m and m/s, rad and rad/s), e.g. a
load swung out by 5° for a free swing, or a gust's aftermath.

Only coordinates that no constraint involves may be moved: a drive or a
closed loop (``Φ(q, t) = 0``) would be violated by an offset, and its rate
``Φ̇ = C q̇`` by a velocity, and the run would start with a constraint force
pulling it back.  That is checked here on the generated Jacobian ``C(q_s)``:
the column of every moved coordinate must be zero.
"""

from __future__ import annotations

import numpy as np

from ..errors import UserError


def initial_state(module, p: np.ndarray, q_statics: np.ndarray, initial: dict, where: str = "initial") -> np.ndarray:
    """The start state ``[q_s + Δq; v; 0; 0]`` of ``initial`` = {coordinate: (offset, velocity)} (SI).

    Raises
    ------
    UserError
        A coordinate the variant does not have, or one a constraint involves
        (named with the constraint and the coordinates that may be moved).
    """
    coords = list(module.COORDINATES)
    n = len(coords)
    x0 = np.concatenate([np.asarray(q_statics, dtype=float), np.zeros(n), [0.0, 0.0]])
    if not initial:
        return x0
    for name in initial:
        if name not in coords:
            raise UserError(f"{where}.{name}: {module.VARIANT} has no coordinate {name!r} "
                            f"(allowed: {', '.join(coords)})")
    _M, _f, C, _d = module.dynamics(x0[:n], np.zeros(n), 0.0, p)
    C = np.asarray(C, dtype=float)
    free = [c for i, c in enumerate(coords) if not np.any(C[:, i])]
    for name, (offset, velocity) in initial.items():
        i = coords.index(name)
        rows = [module.CONSTRAINTS[k] for k in np.flatnonzero(C[:, i])]
        if rows:
            raise UserError(f"{where}.{name}: coordinate {name!r} of {module.VARIANT} is held by the constraint "
                            f"{', '.join(rows)}; an offset or velocity would violate it (allowed: coordinates no "
                            f"drive or closed loop involves: {', '.join(free)})")
        x0[i] += float(offset)
        x0[n + i] = float(velocity)
    return x0
