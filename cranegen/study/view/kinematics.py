"""Forward kinematics in numpy: world poses of a drawing's bodies for many frames at once.

Every body's pose is ``T_i = T_parent · B_i · D(q_i)`` (4×4 homogeneous, m),
``D`` the product of its elementary joints in order (``Tx Ty Tz`` translate
by the coordinate in m, ``Rx Ry Rz`` turn by it in rad) — the same chain the
derivation writes symbolically, here evaluated for ``F`` frames of recorded
coordinates at once.  The drawing (:func:`cranegen.model.drawing.drawing`) is
plain data, so a picture of a run needs neither SymPy nor compiled code.
"""

from __future__ import annotations

import numpy as np


def _elementary(kind: str, value: np.ndarray) -> np.ndarray:
    """``(F, 4, 4)`` transforms of one joint for the ``F`` values of its coordinate."""
    out = np.tile(np.eye(4), (len(value), 1, 1))
    axis = "xyz".index(kind[1].lower())
    if kind[0] == "T":
        out[:, axis, 3] = value
        return out
    c, s = np.cos(value), np.sin(value)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]  # the plane the rotation turns, right-handed about `axis`
    out[:, i, i] = c
    out[:, j, j] = c
    out[:, i, j] = -s
    out[:, j, i] = s
    return out


def body_poses(drawing: dict, q: np.ndarray) -> dict[str, np.ndarray]:
    """World transforms ``(F, 4, 4)`` of every body for coordinates ``q`` of shape ``(F, n)``.

    Parameters
    ----------
    drawing : the drawing's ``bodies`` (parents first) and ``coordinates``
    q : coordinates in the drawing's order (m, rad), one row per frame
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    index = {name: k for k, name in enumerate(drawing["coordinates"])}
    frames = len(q)
    poses = {"world": np.tile(np.eye(4), (frames, 1, 1))}
    for body in drawing["bodies"]:
        T = poses[body["parent"]] @ np.asarray(body["B"], dtype=float)
        for kind, coordinate in body["joints"]:
            T = T @ _elementary(kind, q[:, index[coordinate]])
        poses[body["name"]] = T
    return poses


def transform_points(T: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Points ``(V, 3)`` of a body frame in the world, ``(F, V, 3)``, for poses ``T`` of shape ``(F, 4, 4)``."""
    local = np.asarray(local, dtype=float).reshape(-1, 3)
    return np.einsum("fij,vj->fvi", T[:, :3, :3], local) + T[:, None, :3, 3]


def point_positions(drawing: dict, poses: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """World positions ``(F, 3)`` of the drawing's named points."""
    return {p["name"]: transform_points(poses[p["body"]], np.asarray(p["position"]))[:, 0, :]
            for p in drawing["points"]}
