"""Functions with known Sobol indices, on which both estimators are checked.

* **Ishigami** (Ishigami & Homma 1990), ``x_i ~ U(−π, π)``:
  ``Y = sin x1 + a sin² x2 + b x3⁴ sin x1``, ``a = 7``, ``b = 0.1``;
  smooth, with an interaction of x1 and x3 (ST₃ > 0 although S1₃ = 0).
* **Sobol' G-function** (Saltelli & Sobol' 1995), ``x_i ~ U(0, 1)``:
  ``Y = Π (|4 x_i − 2| + a_i)/(1 + a_i)``; each factor has a kink at 1/2, the
  smaller ``a_i`` the more important ``x_i`` (``a_i = 0``: the kink is the
  whole factor).  Partial variances ``V_i = 1/(3 (1 + a_i)²)``.

The analytic indices are those of Saltelli et al., *Global Sensitivity
Analysis: The Primer* (2008), §4.6 (Ishigami) and §3.6 (G).
"""

from __future__ import annotations

import math

import numpy as np

ISHIGAMI_A, ISHIGAMI_B = 7.0, 0.1
#: the G-function's a_i: one dominant input with its kink (a = 0), then falling importance, one inert
G_A = (0.0, 1.0, 4.5, 9.0, 99.0)


def ishigami(x: np.ndarray, a: float = ISHIGAMI_A, b: float = ISHIGAMI_B) -> np.ndarray:
    """The Ishigami function at the rows of ``x`` (3 columns, each in [−π, π])."""
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices(a: float = ISHIGAMI_A, b: float = ISHIGAMI_B) -> tuple[np.ndarray, np.ndarray]:
    """(S1, ST) of the Ishigami function."""
    v1 = 0.5 * (1 + b * math.pi ** 4 / 5) ** 2
    v2 = a ** 2 / 8
    v13 = b ** 2 * math.pi ** 8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def ishigami_bounds() -> tuple[list[float], list[float]]:
    return [-math.pi] * 3, [math.pi] * 3


def g_function(x: np.ndarray, a=G_A) -> np.ndarray:
    """Sobol's G-function at the rows of ``x`` (one column per ``a_i``, each in [0, 1])."""
    a = np.asarray(a, float)
    return np.prod((np.abs(4 * x - 2) + a) / (1 + a), axis=1)


def g_indices(a=G_A) -> tuple[np.ndarray, np.ndarray]:
    """(S1, ST) of the G-function: ``S_i = V_i / V``, ``ST_i = V_i Π_{j≠i}(1 + V_j) / V``,
    ``V = Π(1 + V_j) − 1``."""
    vi = 1 / (3 * (1 + np.asarray(a, float)) ** 2)
    v = np.prod(1 + vi) - 1
    return vi / v, vi * np.prod(1 + vi) / (1 + vi) / v


def g_bounds(a=G_A) -> tuple[list[float], list[float]]:
    return [0.0] * len(a), [1.0] * len(a)
