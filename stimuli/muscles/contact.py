"""Lip contact: a constraint applied to deformed positions (docs/muscle-model.md).

Knows only node indices and an axis. ``upper[k]`` and ``lower[k]`` are a pair of facing nodes
on the upper and lower inner-lip contours, and ``up`` is the local "up" direction. The gap of
pair k is ``g_k = (p[upper[k]] - p[lower[k]]) . up`` (mm); g_k < 0 means the lips have passed
through each other.

``apply(points, closure)`` sets every gap to ``g'_k = (1 - closure) * max(g_k, 0)``:

* penetrating pairs (g_k < 0) are pushed apart symmetrically to their common midpoint along
  ``up`` (gap 0, the lips touch);
* ``closure`` in [0, 1] pulls open pairs together: 0 leaves them, 1 closes them to touching
  (gap 0), 0.5 halves the gap; each node of the pair moves by half of the correction.

Only the component along ``up`` changes. The correction of pair k, ``delta_k = g'_k - g_k``, is
also spread to neighbouring nodes by optional weights (``spread``): node n of the upper lip
region moves by ``sum_k Wu[n, k] * delta_k / 2`` along +up and node n of the lower lip region by
the same with ``Wl`` along -up, so the lips bend smoothly into contact rather than only the
contour rows moving. :func:`falloff_spread` builds such weights from rest distances.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .errors import MuscleError, check_indices, check_points, check_real, check_vector
from .interpolants import Ramp, resolve_ramp

__all__ = ["LipContact", "falloff_spread"]


def _check_pairs(upper: object, lower: object) -> tuple[np.ndarray, np.ndarray]:
    own = "LipContact"
    u = check_indices(own, "upper", upper)
    lo = check_indices(own, "lower", lower)
    if u.size == 0 or u.size != lo.size:
        raise MuscleError(
            f"{own}: upper has {u.size} nodes and lower {lo.size}; allowed: the same number "
            "(>= 1) of paired node indices"
        )
    if np.unique(u).size != u.size or np.unique(lo).size != lo.size:
        raise MuscleError(
            f"{own}: upper/lower repeat a node index; allowed: each node at most once per contour"
        )
    both = np.intersect1d(u, lo)
    if both.size:
        raise MuscleError(
            f"{own}: nodes {both[:5].tolist()} are in both upper and lower; allowed: disjoint contours"
        )
    return u, lo


def _check_weights(name: str, w: object, m: int) -> sp.csr_matrix:
    allowed = f"an (N, {m}) array or sparse matrix of weights in [0, 1]"
    try:
        mat = sp.csr_matrix(w, dtype=np.float64)
    except (TypeError, ValueError):
        raise MuscleError(f"LipContact: {name} = {w!r}; allowed: {allowed}") from None
    d = mat.data
    if mat.shape[1] != m or not np.all(np.isfinite(d)) or np.any((d < 0.0) | (d > 1.0)):
        raise MuscleError(
            f"LipContact: {name} has shape {mat.shape} or bad values; allowed: {allowed}"
        )
    return mat


class LipContact:
    """Keep paired lip contours from passing through each other; optionally close them.

    upper, lower : (M,) int node indices, paired by position, disjoint, no repeats.
    up : (3,) the direction from the lower lip toward the upper lip (normalised internally).
    spread : optional ``(Wu, Wl)``, each an (N, M) array or scipy sparse matrix of weights in
        [0, 1]: how much of pair k's correction neighbouring node n of the upper (lower) lip
        takes. Rows of the contour nodes themselves are ignored (they always take all of it).
    """

    __slots__ = ("_upper", "_lower", "_up", "_wu", "_wl")

    def __init__(
        self, upper: object, lower: object, up: object = (0.0, 1.0, 0.0), spread: object = None
    ) -> None:
        self._upper, self._lower = _check_pairs(upper, lower)
        u = check_vector("LipContact", "up", up, nonzero=True)
        self._up = u / np.linalg.norm(u)
        self._wu = self._wl = None
        if spread is not None:
            try:
                wu, wl = spread  # type: ignore[misc]
            except (TypeError, ValueError):
                raise MuscleError(
                    "LipContact: spread must be a pair (Wu, Wl); allowed: None or two (N, M) "
                    "weight matrices"
                ) from None
            m = self._upper.size
            wu, wl = (
                _check_weights("spread[0] (Wu)", wu, m),
                _check_weights("spread[1] (Wl)", wl, m),
            )
            if wu.shape != wl.shape:
                raise MuscleError(
                    f"LipContact: spread shapes {wu.shape} and {wl.shape}; allowed: both (N, {m})"
                )
            contour = np.concatenate([self._upper, self._lower])
            if contour.max() >= wu.shape[0]:
                raise MuscleError(
                    f"LipContact: spread has {wu.shape[0]} rows but contour index {contour.max()}; "
                    "allowed: one row per mesh node"
                )
            keep = np.ones(wu.shape[0])
            keep[contour] = 0.0
            diag = sp.diags(keep)
            self._wu = (diag @ wu).tocsr()
            self._wl = (diag @ wl).tocsr()
            self._wu.eliminate_zeros()
            self._wl.eliminate_zeros()

    @property
    def upper(self) -> np.ndarray:
        """(M,) int64 upper contour node indices."""
        return self._upper.copy()

    @property
    def lower(self) -> np.ndarray:
        """(M,) int64 lower contour node indices."""
        return self._lower.copy()

    @property
    def up(self) -> np.ndarray:
        """(3,) float64 unit up axis."""
        return self._up.copy()

    def _points(self, points: object, where: str) -> np.ndarray:
        p = check_points(where, "points", points)
        need = max(int(self._upper.max()), int(self._lower.max())) + 1
        rows = self._wu.shape[0] if self._wu is not None else None
        if p.shape[0] < need or (rows is not None and p.shape[0] != rows):
            want = rows if rows is not None else f">= {need}"
            raise MuscleError(f"{where}: points has {p.shape[0]} rows; allowed: {want} rows")
        return p

    def gaps(self, points: object) -> np.ndarray:
        """(M,) float64 mm: the signed gap of each pair along ``up`` (< 0: interpenetrating)."""
        p = self._points(points, "LipContact.gaps")
        return (p[self._upper] - p[self._lower]) @ self._up

    def apply(self, points: object, closure: float = 0.0) -> np.ndarray:
        """New positions (N, 3) float64 mm with every gap set to ``(1 - closure) * max(gap, 0)``.

        points : (N, 3) mm, typically the output of ``MuscleModel.deform``.
        closure : in [0, 1]; 0 only resolves interpenetration, 1 closes the lips completely.
        """
        c = check_real("LipContact.apply", "closure", closure, lo=0.0, hi=1.0)
        p = self._points(points, "LipContact.apply")
        out = np.array(p, dtype=np.float64, copy=True)
        g = (p[self._upper] - p[self._lower]) @ self._up
        half = 0.5 * ((1.0 - c) * np.maximum(g, 0.0) - g)
        if not np.any(half):
            return out
        out[self._upper] += np.multiply.outer(half, self._up)
        out[self._lower] -= np.multiply.outer(half, self._up)
        if self._wu is not None:
            out += np.multiply.outer(self._wu @ half - self._wl @ half, self._up)
        return out


def falloff_spread(
    points: object,
    contour: object,
    region: object,
    radius: float,
    interpolant: str | Ramp = "cosine",
) -> sp.csr_matrix:
    """Weights (N, M) that spread a contour's correction onto nearby nodes.

    points : (N, 3) mm rest positions. contour : (M,) int, the contour (``upper`` or ``lower``).
    region : (k,) int, the nodes allowed to follow (e.g. the upper lip's vertices).
    radius : mm > 0. Each region node takes ``ramp(d / radius)`` of its NEAREST contour node's
    correction, d being their rest distance; nodes at d >= radius take none. Rows sum to <= 1.
    Returns a CSR matrix usable as one half of ``LipContact(spread=(Wu, Wl))``.
    """
    own = "falloff_spread"
    p = check_points(own, "points", points)
    n = p.shape[0]
    con = check_indices(own, "contour", contour, n)
    reg = check_indices(own, "region", region, n)
    r = check_real(own, "radius", radius, lo=0.0, lo_open=True)
    _, ramp = resolve_ramp(own, interpolant)
    if con.size == 0:
        raise MuscleError(f"{own}: contour is empty; allowed: at least one node index")
    from scipy.spatial import cKDTree  # only needed here; keeps package import light

    dist, k = cKDTree(p[con]).query(p[reg])
    near = dist < r
    w = ramp(np.clip(dist[near] / r, 0.0, 1.0))
    return sp.csr_matrix((w, (reg[near], k[near])), shape=(n, con.size))
