"""A sparse polynomial-chaos surrogate of one output, its Sobol indices, their bootstrap intervals and Q².

The regression, the model selection, the leave-one-out error and the
indices are OpenTURNS' (docs/sensitivity.md says why this library):

* **basis**: the inputs are independent uniforms, so the orthonormal
  polynomials are Legendre's (:class:`openturns.OrthogonalProductPolynomialFactory`
  of each marginal's :class:`~openturns.StandardDistributionPolynomialFactory`),
  truncated by total degree ``p`` and a hyperbolic q-norm (``q < 1`` keeps
  the high-degree terms of few variables, where smooth functions keep their
  variance — Blatman & Sudret 2011);
* **sparse fit**: least-angle regression picks the terms, the corrected
  leave-one-out error picks where to stop on its path
  (:class:`~openturns.LeastSquaresMetaModelSelectionFactory` of
  :class:`~openturns.LARS` and :class:`~openturns.CorrectedLeaveOneOut`);
* **degree by cross-validation**: ``p`` rises through the candidates while
  the leave-one-out Q² (:class:`~openturns.FunctionalChaosValidation`, the
  analytical LOO of the least-squares fit on the selected terms) improves;
  the best ``p`` is kept;
* **indices**: S1 and ST from the coefficients
  (:class:`~openturns.FunctionalChaosSobolIndices`, Sudret 2008);
* **intervals**: the design is resampled with replacement and the
  coefficients of the selected terms refitted by least squares (LAPACK's,
  through numpy, on the library's design matrix) on each resample, the indices taken from
  each refit's coefficients; the interval is the resamples' central ``confidence`` range,
  reported as its half-width.  The terms are selected once, on the whole
  design, as in the bootstrap PCE of Marelli & Sudret (2018): rerunning
  LARS on every resample costs a second or more per cell and resample on
  this machine (17 inputs), and what it would add — the spread of the
  selection — is what Q² already says is small when it is near 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the largest total degree tried by default, and the candidates, in order until Q² stops improving.  The
#: late phases' δ varies with the hang depth more than a cubic follows (the free swing's phase at the
#: window's end): on the default study's 256 points, degree ≤ 5 at q = 0.5 makes 55 of 60 cells good
#: where degree ≤ 3 at q = 0.75 made 48 (docs/sensitivity.md)
DEGREE_MAX = 5
DEGREES = tuple(range(1, DEGREE_MAX + 1))
#: hyperbolic q-norm of the candidate basis: 0.5 keeps every univariate term up to degree 5 and of the
#: interactions only the bilinear ones (17 inputs: 222 candidates at degree 5)
Q_NORM = 0.5


@dataclass
class Surrogate:
    """A cell's fitted expansion: what was chosen, how good it is, and its indices with their intervals."""

    degree: int
    terms: int  # selected basis terms (the constant included)
    q2: float  # leave-one-out Q² of the chosen expansion
    S1: np.ndarray
    ST: np.ndarray
    S1_conf: np.ndarray | None = None  # confidence half-widths, from the bootstrap
    ST_conf: np.ndarray | None = None
    q2_by_degree: dict | None = None
    n_used: int = 0
    _result: object = None  # the OpenTURNS FunctionalChaosResult

    def as_dict(self) -> dict:
        """The arrays and numbers of the surrogate, as the study's results hold them."""
        return {"S1": self.S1, "ST": self.ST, "S1_conf": self.S1_conf, "ST_conf": self.ST_conf, "q2": self.q2,
                "degree": self.degree, "terms": self.terms, "n_used": self.n_used,
                "q2_by_degree": self.q2_by_degree}


def _ot():
    import openturns as ot

    ot.Log.Show(ot.Log.NONE)
    # one thread per fit: the study fits its cells in parallel processes (the Dask workers), and threads
    # inside each fit oversubscribe a shared machine (a 3-input degree-10 fit: 13.5 s with the default
    # threads, 6.9 s with one, at load 16 on 2 cores)
    ot.TBB.SetThreadsNumber(1)  # its warnings (e.g. a LOO near a singular design) reach the user as Q², not text
    # LOO Q² of an expansion whose terms LARS picked: the library computes it on the selected terms and
    # asks for this switch to do so (the selection itself is not repeated per left-out point)
    ot.ResourceMap.SetAsBool("FunctionalChaosValidation-ModelSelection", True)
    # the selection's least-squares solves: Cholesky is 1.4-1.9x faster than the default SVD here, and the
    # Legendre design of a space-filling sample is well conditioned
    ot.ResourceMap.SetAsString("LeastSquaresMetaModelSelection-DecompositionMethod", "Cholesky")
    return ot


def distribution(lower, upper):
    """The independent uniform inputs ``U(lower_i, upper_i)`` as an OpenTURNS distribution."""
    ot = _ot()
    return ot.JointDistribution([ot.Uniform(float(a), float(b)) for a, b in zip(lower, upper)])


def _expansion(x: np.ndarray, y: np.ndarray, dist, degree: int, q_norm: float):
    ot = _ot()
    d = x.shape[1]
    enum = ot.HyperbolicAnisotropicEnumerateFunction(d, q_norm)
    basis = ot.OrthogonalProductPolynomialFactory(
        [ot.StandardDistributionPolynomialFactory(dist.getMarginal(i)) for i in range(d)], enum)
    size = enum.getBasisSizeFromTotalDegree(degree)
    selection = ot.LeastSquaresMetaModelSelectionFactory(ot.LARS(), ot.CorrectedLeaveOneOut())
    algo = ot.FunctionalChaosAlgorithm(ot.Sample(x), ot.Sample(y.reshape(-1, 1)), dist,
                                       ot.FixedStrategy(basis, size), ot.LeastSquaresStrategy(selection))
    algo.run()
    return algo.getResult()


def _q2(result) -> float:
    """Leave-one-out Q² of an expansion (−inf where it has as many terms as points: no LOO)."""
    ot = _ot()
    if result.getIndices().getSize() >= result.getInputSample().getSize():
        return -math.inf
    return float(ot.FunctionalChaosValidation(result).computeR2Score()[0])


def _indices(result, d: int) -> tuple[np.ndarray, np.ndarray]:
    ot = _ot()
    sobol = ot.FunctionalChaosSobolIndices(result)
    return (np.array([sobol.getSobolIndex(i) for i in range(d)]),
            np.array([sobol.getSobolTotalIndex(i) for i in range(d)]))


def fit(x: np.ndarray, y: np.ndarray, lower, upper, degrees=DEGREES, q_norm: float = Q_NORM) -> Surrogate | None:
    """The sparse expansion of ``y`` over ``x`` (rows: points) whose degree gives the best LOO Q².

    Parameters
    ----------
    x : (n, d) array, inputs in their own units, each within ``[lower_i, upper_i]``
    y : (n,) array, the output; points where it is not finite are left out
    lower, upper : the uniform ranges of the inputs
    degrees : candidate total degrees, ascending; the next is tried while Q² improves
    q_norm : hyperbolic truncation of the candidate basis, in (0, 1]

    Returns
    -------
    Surrogate or None
        None if fewer than 2 finite points are left or ``y`` does not vary there (no indices).
    """
    keep = np.isfinite(y)
    x, y = np.asarray(x, float)[keep], np.asarray(y, float)[keep]
    if len(y) < 2 or not np.var(y) > 0:
        return None
    dist = distribution(lower, upper)
    best, best_q2, by_degree = None, -math.inf, {}
    for p in degrees:
        result = _expansion(x, y, dist, p, q_norm)
        q2 = _q2(result)
        by_degree[p] = q2
        if best is not None and not q2 > best_q2:
            break  # the next degree overfits: the LOO error rose
        best, best_q2, best_p = result, q2, p
    s1, st = _indices(best, x.shape[1])
    return Surrogate(best_p, int(best.getIndices().getSize()), best_q2, s1, st, q2_by_degree=by_degree,
                     n_used=len(y), _result=best)


def variance_shares(result) -> tuple[np.ndarray, np.ndarray]:
    """Which terms of ``result`` carry each input's S1 and ST: boolean (inputs × terms) masks.

    A term of multi-index α belongs to S1 of input i if α is nonzero in i alone, to ST of i if α is
    nonzero in i (the sums of squared orthonormal coefficients of Sudret 2008, eqs. 37-38).
    """
    enum = result.getOrthogonalBasis().getEnumerateFunction()
    alpha = np.array([list(enum(int(k))) for k in result.getIndices()])
    nonzero = alpha.T > 0  # inputs x terms
    only = nonzero & (nonzero.sum(axis=0) == 1)
    return only, nonzero


def indices_of(coefficients: np.ndarray, only: np.ndarray, nonzero: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """S1 and ST of one set of coefficients over the terms of :func:`variance_shares` (the constant term has
    no input: its square is not variance)."""
    c2 = np.asarray(coefficients, float) ** 2
    variance = c2[nonzero.any(axis=0)].sum()
    if not variance > 0:
        return np.zeros(len(only)), np.zeros(len(only))
    return only @ c2 / variance, nonzero @ c2 / variance


def bootstrap(s: Surrogate, resamples: int, confidence: float, seed: int) -> Surrogate:
    """``s`` with the half-widths of its S1 and ST intervals: the design resampled ``resamples`` times with
    replacement, the selected terms' coefficients refitted on each (module docstring).

    Each refit's indices are its squared coefficients summed per input (:func:`indices_of`) — what
    :class:`~openturns.FunctionalChaosSobolIndices` computes, at a hundredth of the cost of building a
    result object per resample (the test suite checks the two agree on the full fit).  A resample with no
    more distinct points than the expansion has terms cannot be refitted and is skipped; if more than half
    are, the half-widths are infinite (the design is too small to say).
    """
    ot = _ot()
    r = s._result
    y = np.array(r.getOutputSample())[:, 0]
    basis = r.getReducedBasis()
    z = r.getTransformation()(r.getInputSample())
    design = np.array(ot.DesignProxy(z, basis).computeDesign(list(range(len(basis)))))
    only, nonzero = variance_shares(r)
    d = only.shape[0]
    rng = np.random.default_rng(seed)
    s1s, sts = [], []
    for _ in range(resamples):
        rows = rng.integers(0, len(y), len(y))
        if len(np.unique(rows)) <= len(basis):
            # fewer distinct points than terms: the refit is not determined (a design too small for its
            # expansion); such resamples are counted as lost, not fitted
            continue
        # LAPACK's least squares (numpy): OpenTURNS' QRMethod gives the same coefficients, but copying the
        # resampled matrix into it element by element costs 20x the solve
        coef = np.linalg.lstsq(design[rows], y[rows], rcond=None)[0]
        a, b = indices_of(coef, only, nonzero)
        s1s.append(a)
        sts.append(b)
    if len(sts) < resamples / 2:  # most resamples could not be refitted: no interval to trust
        s.S1_conf = s.ST_conf = np.full(d, np.inf)
        return s
    tail = 100 * (1 - confidence) / 2
    half = lambda v: (np.percentile(v, 100 - tail, axis=0) - np.percentile(v, tail, axis=0)) / 2  # noqa: E731
    s.S1_conf, s.ST_conf = half(np.array(s1s)), half(np.array(sts))
    return s


def analyse(x: np.ndarray, y: np.ndarray, lower, upper, *, degrees=DEGREES, q_norm: float = Q_NORM,
            resamples: int = 200, confidence: float = 0.95, seed: int = 1) -> dict | None:
    """:func:`fit` then :func:`bootstrap`: one cell's S1, ST, half-widths, Q², degree (None: no variance)."""
    s = fit(x, y, lower, upper, degrees, q_norm)
    if s is None:
        return None
    return bootstrap(s, resamples, confidence, seed).as_dict()
