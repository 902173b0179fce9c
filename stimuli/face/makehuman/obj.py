"""Reading the hm08 base mesh (a Wavefront OBJ of quads) with its groups and UVs.

MakeHuman's units are decimetres; :data:`MM_PER_UNIT` converts.  Its axes are lipstim's:
+y up, the face looking toward +z, x toward the figure's left.  The body's vertices come
first (indices 0..13379); helper geometry (eyes, lashes, teeth, tongue, hair) and the joint
cubes follow, each in its own group.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from visemes.errors import LipstimError

#: MakeHuman's mesh unit is the decimetre.
MM_PER_UNIT = 100.0


@dataclass(frozen=True)
class ObjMesh:
    """A quad mesh with groups.

    Attributes
    ----------
    vertices : (N, 3) float64, in the file's units (decimetres for hm08).
    uvs : (T, 2) float64, texture coordinates in [0, 1].
    groups : dict name -> (quads, quad_uvs): (M, 4) int64 vertex indices (0-based) and the
        matching (M, 4) int64 indices into ``uvs`` (-1 where the file gives none).
    """

    vertices: np.ndarray
    uvs: np.ndarray
    groups: dict

    def group_vertices(self, name: str) -> np.ndarray:
        """Sorted unique vertex indices used by group ``name``."""
        return np.unique(self.groups[name][0])

    def joint(self, name: str) -> np.ndarray:
        """Centre of a joint cube ``joint-NAME`` (file units)."""
        return self.vertices[self.group_vertices(f"joint-{name}")].mean(axis=0)


def read_obj(path: str | Path) -> ObjMesh:
    """Read an OBJ of quads (``v``, ``vt``, ``g`` and ``f v/vt ...`` lines).

    Raises :class:`LipstimError` naming the file and line for anything else it cannot use.
    """
    path = Path(path)
    verts, uvs, groups = [], [], {}
    current = None
    with path.open(encoding="utf-8") as fh:
        for lineno, line in enumerate(fh, 1):
            tag, _, rest = line.partition(" ")
            try:
                if tag == "v":
                    verts.append([float(x) for x in rest.split()[:3]])
                elif tag == "vt":
                    uvs.append([float(x) for x in rest.split()[:2]])
                elif tag == "g":
                    current = rest.strip()
                    groups.setdefault(current, ([], []))
                elif tag == "f":
                    corners = [c.split("/") for c in rest.split()]
                    if len(corners) != 4 or current is None:
                        raise ValueError("expected a quad inside a group")
                    groups[current][0].append([int(c[0]) - 1 for c in corners])
                    groups[current][1].append(
                        [int(c[1]) - 1 if len(c) > 1 and c[1] else -1 for c in corners]
                    )
            except (ValueError, IndexError) as exc:
                raise LipstimError(f"{path}:{lineno}: cannot read this OBJ line ({exc})") from None
    v = np.asarray(verts, dtype=np.float64)
    out = {
        name: (
            np.asarray(q, dtype=np.int64).reshape(-1, 4),
            np.asarray(t, dtype=np.int64).reshape(-1, 4),
        )
        for name, (q, t) in groups.items()
    }
    for name, (q, _) in out.items():
        if q.size and (q.min() < 0 or q.max() >= len(v)):
            raise LipstimError(f"{path}: group {name} indexes a vertex that does not exist")
    return ObjMesh(v, np.asarray(uvs, dtype=np.float64).reshape(-1, 2), out)
