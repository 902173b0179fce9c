"""MuscleModel: a rig of muscles plus a jaw acting on one mesh, frame by frame.

Per frame (docs/muscle-model.md):

1. muscles. ``mode="summed"`` (default): each muscle's displacement is computed from the REST pose
   and the displacements are added. Both linear methods and the sphincter are linear in the
   activation, so each muscle's field at activation 1 is computed once, at construction, and
   stored as one sparse matrix; a frame is ``rest + F @ a`` (order-independent).
   ``mode="sequential"``: each muscle acts on the running positions, in rig order (the book's
   behaviour). A node that no earlier muscle has moved is still at rest, so it takes the
   precomputed rest field; the field is re-evaluated only at nodes already moved that could have
   entered the muscle's zone (within its reach plus the largest distance the earlier muscles can
   have moved that node). The result is that of evaluating every node, at a fraction of the cost.
2. degrees of mobility: the total muscle displacement of each node is smoothly clamped to the
   node's bound (see :mod:`stimuli.muscles.mobility`).
3. the jaw rotation (weighted by angle; see :mod:`stimuli.muscles.hinge`). ``rigid`` parts (lower
   teeth, tongue) get weight 1 and are not deformed by muscles; ``static`` parts (an extension:
   upper teeth, eyeballs) are moved by neither.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import scipy.sparse as sp

from .errors import (
    MuscleError,
    check_activation,
    check_choice,
    check_indices,
    check_points,
    check_real,
)
from .jaw import Jaw
from .linear import LinearMuscle, check_method
from .mobility import node_bounds, smooth_clamp
from .sphincter import SphincterMuscle

__all__ = ["MODES", "MuscleModel"]

MODES = ("summed", "sequential")

Muscle = LinearMuscle | SphincterMuscle


class MuscleModel:
    """A face rig: rest mesh, named muscles, optional jaw.

    rest : (N, 3) float64 mm, the rest pose.
    muscles : mapping name -> LinearMuscle | SphincterMuscle; its order is the rig order.
    jaw : optional :class:`Jaw` with N weights.
    mode : "summed" (default) or "sequential".
    method : linear-muscle method, "waters1987" (default) or "parke-waters-1996".
    bound_ceiling : mm, > 0: no node's muscle displacement exceeds it (default 25).
    rigid : optional mapping name -> (k,) int node indices riding the jaw rigidly (weight 1,
        untouched by muscles); needs a jaw.
    static : optional (k,) int node indices that neither muscles nor the jaw move (extension).
    """

    __slots__ = (
        "_rest",
        "_names",
        "_muscles",
        "_index",
        "_mode",
        "_method",
        "_ceiling",
        "_jaw",
        "_reach",
        "_bound",
        "_count",
        "_union",
        "_matrix",
        "_seq_nodes",
        "_seq_cands",
        "_seq_rest",
        "_seq_bound",
        "_rigid",
    )

    def __init__(
        self,
        rest: object,
        muscles: Mapping[str, Muscle],
        jaw: Jaw | None = None,
        mode: str = "summed",
        method: str = "waters1987",
        bound_ceiling: float = 25.0,
        rigid: Mapping[str, object] | None = None,
        static: object = None,
    ) -> None:
        own = "MuscleModel"
        r = np.array(check_points(own, "rest", rest), dtype=np.float64, copy=True)
        r.setflags(write=False)
        n = r.shape[0]
        self._rest = r
        self._mode = check_choice(own, "mode", mode, MODES)
        check_method(own, method)
        self._method = method
        self._ceiling = check_real(own, "bound_ceiling", bound_ceiling, lo=0.0, lo_open=True)
        if not isinstance(muscles, Mapping):
            raise MuscleError(
                f"{own}: muscles = {type(muscles).__name__}; allowed: a mapping name -> "
                "LinearMuscle | SphincterMuscle"
            )
        for name, m in muscles.items():
            if not isinstance(name, str) or not name:
                raise MuscleError(f"{own}: muscle name {name!r}; allowed: a non-empty string")
            if not isinstance(m, LinearMuscle | SphincterMuscle):
                raise MuscleError(
                    f"{own}: muscles[{name!r}] = {type(m).__name__}; "
                    "allowed: LinearMuscle or SphincterMuscle"
                )
        self._names = tuple(muscles)
        self._muscles = tuple(muscles[k] for k in self._names)
        self._index = {k: i for i, k in enumerate(self._names)}

        movable = np.ones(n, dtype=bool)
        weights = None
        if jaw is not None:
            if not isinstance(jaw, Jaw):
                raise MuscleError(f"{own}: jaw = {type(jaw).__name__}; allowed: a Jaw or None")
            if jaw.weights.size != n:
                raise MuscleError(
                    f"{own}: jaw has {jaw.weights.size} weights; allowed: one per rest node ({n})"
                )
            weights = jaw.weights.copy()
        self._rigid: dict[str, np.ndarray] = {}
        if rigid:
            if jaw is None:
                raise MuscleError(
                    f"{own}: rigid = {sorted(rigid)!r} but jaw is None; allowed: rigid parts "
                    "only with a jaw"
                )
            for part, idx in rigid.items():
                ii = check_indices(own, f"rigid[{part!r}]", idx, n)
                ii.setflags(write=False)
                self._rigid[str(part)] = ii
                movable[ii] = False
                weights[ii] = 1.0
        if static is not None:
            ii = check_indices(own, "static", static, n)
            movable[ii] = False
            if weights is not None:
                weights[ii] = 0.0
        self._jaw = None if jaw is None else Jaw(jaw.pivot, jaw.axis, weights)

        # -- summed: one sparse field matrix over the union of supports ---------------------
        fields = []
        for m in self._muscles:
            idx, vec = m.sparse_field(r, method)
            keep = movable[idx]
            fields.append((idx[keep], vec[keep]))
        union = np.unique(np.concatenate([f[0] for f in fields])) if fields else np.zeros(0, int)
        reach = np.zeros(n)
        count = np.zeros(n, dtype=np.int64)
        rows, cols, data = [], [], []
        for j, (idx, vec) in enumerate(fields):
            mag = np.sqrt(np.einsum("ij,ij->i", vec, vec))
            np.maximum.at(reach, idx, mag)
            count[idx] += mag > 0.0
            pos = np.searchsorted(union, idx)
            rows.append((3 * pos[:, None] + np.arange(3)).ravel())
            cols.append(np.full(3 * idx.size, j))
            data.append(vec.ravel())
        shape = (3 * union.size, len(self._muscles))
        if rows:
            mat = sp.csr_matrix(
                (np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))), shape=shape
            )
        else:
            mat = sp.csr_matrix(shape)
        self._union = union
        self._matrix = mat
        self._reach = reach
        self._bound = node_bounds(reach, self._ceiling)
        self._count = count
        for arr in (self._union, self._reach, self._bound, self._count):
            arr.setflags(write=False)

        # -- sequential: per muscle, every node that could reach its zone --------------------
        self._seq_nodes = self._seq_cands = self._seq_rest = self._seq_bound = None
        if self._mode == "sequential":
            # slack[i] bounds how far node i can have moved before muscle j acts: the sum of
            # the largest moves of the earlier muscles whose candidate sets hold node i.
            # A node outside every earlier candidate set is still at rest, so this is exact.
            slack = np.zeros(n)
            cands = []
            for m in self._muscles:
                c = np.flatnonzero(m.reach_mask(r, slack) & movable)
                slack[c] += m.max_displacement(method)
                cands.append(c)
            nodes = np.unique(np.concatenate(cands)) if cands else np.zeros(0, int)
            self._seq_nodes = nodes
            self._seq_cands = tuple(np.searchsorted(nodes, c) for c in cands)
            self._seq_rest = tuple((np.searchsorted(nodes, i), v) for i, v in fields)
            self._seq_bound = self._bound[nodes]

    # -- introspection --------------------------------------------------------------------
    @property
    def names(self) -> tuple[str, ...]:
        """Muscle names in rig order."""
        return self._names

    @property
    def muscles(self) -> Mapping[str, Muscle]:
        """Name -> muscle, in rig order (a fresh dict)."""
        return dict(zip(self._names, self._muscles, strict=True))

    @property
    def rest(self) -> np.ndarray:
        """(N, 3) float64 mm rest pose (read-only)."""
        return self._rest

    @property
    def mode(self) -> str:
        return self._mode

    @property
    def method(self) -> str:
        return self._method

    @property
    def jaw(self) -> Jaw | None:
        """The jaw actually applied (rigid parts at weight 1, static parts at 0), or None."""
        return self._jaw

    @property
    def rigid(self) -> dict[str, np.ndarray]:
        """Part name -> (k,) int64 node indices riding the jaw rigidly (a fresh dict)."""
        return dict(self._rigid)

    @property
    def reach(self) -> np.ndarray:
        """(N,) float64 mm: largest single-muscle displacement of each node at activation 1."""
        return self._reach

    @property
    def bound(self) -> np.ndarray:
        """(N,) float64 mm: each node's degree of mobility (bound on muscle displacement)."""
        return self._bound

    @property
    def attractor_count(self) -> np.ndarray:
        """(N,) int64: how many muscles move each node from rest."""
        return self._count

    @property
    def common_attractors(self) -> np.ndarray:
        """(k,) int64 ascending: nodes moved by two or more muscles."""
        return np.flatnonzero(self._count >= 2)

    def __repr__(self) -> str:
        return (
            f"MuscleModel(<{self._rest.shape[0]} nodes>, muscles={list(self._names)}, "
            f"jaw={self._jaw is not None}, mode={self._mode!r}, method={self._method!r}, "
            f"bound_ceiling={self._ceiling:g})"
        )

    # -- per frame ------------------------------------------------------------------------
    def activation_vector(self, activations: Mapping[str, float]) -> np.ndarray:
        """(M,) float64 activations in rig order; missing names are 0.

        Raises MuscleError for unknown names (listing the valid ones) and for values that are
        not finite or outside [-1, 1].
        """
        own = "MuscleModel.deform"
        if not isinstance(activations, Mapping):
            raise MuscleError(
                f"{own}: activations = {type(activations).__name__}; allowed: a mapping "
                "muscle name -> activation in [-1, 1]"
            )
        a = np.zeros(len(self._names))
        unknown = [k for k in activations if k not in self._index]
        if unknown:
            valid = ", ".join(map(repr, self._names)) or "(none: the model has no muscles)"
            raise MuscleError(
                f"{own}: unknown muscle name(s) {', '.join(map(repr, unknown))}; "
                f"allowed: one of {valid}"
            )
        for k, v in activations.items():
            a[self._index[k]] = check_activation(own, f"activations[{k!r}]", v)
        return a

    def muscle_displacement(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clamped muscle displacement for activation vector ``a`` (M,) in rig order.

        Returns ``(idx, disp)``: (k,) int64 node indices and (k, 3) float64 mm; other nodes do
        not move. ``a`` is trusted (see :meth:`activation_vector`).
        """
        if self._mode == "summed":
            disp = (self._matrix @ a).reshape(-1, 3)
            return self._union, smooth_clamp(disp, self._bound[self._union])
        # A node no earlier muscle has moved is still exactly at rest, so its field is the
        # precomputed rest field; only candidates that have already moved are re-evaluated.
        nodes = self._seq_nodes
        start = self._rest[nodes]
        pos = start.copy()
        moved = np.zeros(nodes.size, dtype=bool)
        for m, cand, (sup, f_rest), aj in zip(
            self._muscles, self._seq_cands, self._seq_rest, a, strict=True
        ):
            if aj == 0.0:
                continue
            again = cand[moved[cand]]
            fresh = ~moved[sup]
            if again.size:
                idx, vec = m.sparse_field(pos[again], self._method)
                pos[again[idx]] += aj * vec
                moved[again[idx]] = True
            pos[sup[fresh]] += aj * f_rest[fresh]
            moved[sup] = True
        return nodes, smooth_clamp(pos - start, self._seq_bound)

    def deform(self, activations: Mapping[str, float], jaw_deg: float = 0.0) -> np.ndarray:
        """Positions (N, 3) float64 mm for one frame.

        activations : muscle name -> activation in [-1, 1] (missing muscles are 0).
        jaw_deg : jaw rotation in degrees, |jaw_deg| <= 90; must be 0 without a jaw.
        """
        a = self.activation_vector(activations)
        if self._jaw is None:
            jd = check_real("MuscleModel.deform", "jaw_deg", jaw_deg)
            if jd != 0.0:
                raise MuscleError(
                    f"MuscleModel.deform: jaw_deg = {jaw_deg!r} but the model has no jaw; "
                    "allowed: 0"
                )
            theta = 0.0
        else:
            theta = np.radians(self._jaw.check_angle(jaw_deg))
        out = np.array(self._rest, copy=True)
        if np.any(a):
            idx, disp = self.muscle_displacement(a)
            out[idx] += disp
        if theta != 0.0:
            self._jaw.rotate_into(out, theta)
        return out
