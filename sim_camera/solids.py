"""The solid boxes of a scene as arrays: faces, hidden faces, and an exact back-to-front order.

Shared by the renderer and the geometric ground truth, so both see exactly the
same faces in the same order. Face f of box b is ``6 * b + 2 * axis + side``
(side 0: the face at the box's low coordinate on ``axis``, outward normal
-axis; side 1: the high face, normal +axis).
"""

import functools

import numpy as np
from numpy.typing import NDArray

from sim_camera.scene import Scene


class SceneSolids:
    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        lo, hi, box_obj = [], [], []
        for oi, obj in enumerate(scene.objects):
            for b in obj.boxes:
                lo.append(b.lo_ned_m)
                hi.append(b.hi_ned_m)
                box_obj.append(oi)
        nb = len(lo)
        self.n_boxes = nb
        self.lo = np.array(lo, dtype=float).reshape(nb, 3)
        self.hi = np.array(hi, dtype=float).reshape(nb, 3)
        self.box_obj = np.array(box_obj, dtype=int)
        quads, axis, side, coord, fbox = [], [], [], [], []
        for bi in range(nb):
            blo, bhi = self.lo[bi], self.hi[bi]
            for a in range(3):
                u_ax, v_ax = (k for k in range(3) if k != a)
                for s, c in ((0, blo[a]), (1, bhi[a])):
                    q = np.empty((4, 3))
                    q[:, a] = c
                    q[:, u_ax] = [blo[u_ax], bhi[u_ax], bhi[u_ax], blo[u_ax]]
                    q[:, v_ax] = [blo[v_ax], blo[v_ax], bhi[v_ax], bhi[v_ax]]
                    quads.append(q)
                    axis.append(a)
                    side.append(s)
                    coord.append(c)
                    fbox.append(bi)
        nf = len(quads)
        self.n_faces = nf
        self.face_quads = np.array(quads).reshape(nf, 4, 3)
        self.face_axis = np.array(axis, dtype=int)
        self.face_sign = np.where(np.array(side, dtype=int) == 1, 1.0, -1.0)
        self.face_coord = np.array(coord, dtype=float)
        self.face_box = np.array(fbox, dtype=int)
        self.face_obj = self.box_obj[self.face_box] if nf else np.zeros(0, dtype=int)
        self.box_faces = [list(range(6 * bi, 6 * bi + 6)) for bi in range(nb)]
        self.face_hidden = self._hidden_faces()
        self.edge_adjacent, self.edge_coplanar, self.edge_coplanar_full = self._edge_neighbours()
        (
            self._pair_i,
            self._pair_j,
            self._pair_axis,
            self._pair_s,
            self._pair_ilow,
        ) = self._separating_planes()
        self._order_cache: dict[bytes, list[int]] = {}

    def face_normal(self, f: int) -> NDArray[np.float64]:
        n = np.zeros(3)
        n[self.face_axis[f]] = self.face_sign[f]
        return n

    def _hidden_faces(self) -> NDArray[np.bool_]:
        """Faces wholly covered by touching faces of other boxes can never be seen."""
        nf = self.n_faces
        hidden = np.zeros(nf, dtype=bool)
        flo = self.face_quads.min(axis=1) if nf else np.zeros((0, 3))
        fhi = self.face_quads.max(axis=1) if nf else np.zeros((0, 3))
        for f in range(nf):
            a = self.face_axis[f]
            uv = [k for k in range(3) if k != a]
            area = float(np.prod(fhi[f, uv] - flo[f, uv]))
            cand = (
                (self.face_box != self.face_box[f])
                & (self.face_axis == a)
                & (self.face_sign != self.face_sign[f])
                & (np.abs(self.face_coord - self.face_coord[f]) <= 1e-9)
            )
            covered = 0.0
            for g in np.nonzero(cand)[0]:
                ov = np.minimum(fhi[f, uv], fhi[g, uv]) - np.maximum(flo[f, uv], flo[g, uv])
                covered += float(np.prod(np.clip(ov, 0.0, None)))
            hidden[f] = area > 0.0 and covered >= area * (1.0 - 1e-9)
        return hidden

    def _edge_neighbours(
        self,
    ) -> tuple[NDArray[np.int_], NDArray[np.int_], NDArray[np.bool_]]:
        """What continues each face's surface across each of its four edges.

        Edge k of a face runs from quad vertex k to k + 1. ``edge_adjacent`` (F, 4): the
        face of the same box across the edge (around the box's corner).
        ``edge_coplanar`` (F, 4, M): faces of other boxes in the same plane, facing the
        same way, that touch the edge from the other side (-1 pads);
        ``edge_coplanar_full`` (F, 4): whether they cover the whole edge.
        """
        nf = self.n_faces
        adjacent = np.zeros((nf, 4), dtype=int)
        lists: list[list[list[int]]] = [[[] for _ in range(4)] for _ in range(nf)]
        full = np.zeros((nf, 4), dtype=bool)
        flo = self.face_quads.min(axis=1) if nf else np.zeros((0, 3))
        fhi = self.face_quads.max(axis=1) if nf else np.zeros((0, 3))
        for f in range(nf):
            a = self.face_axis[f]
            b = self.face_box[f]
            u_ax, v_ax = (k for k in range(3) if k != a)
            # (axis the edge sits at, side of the face it sits on, axis it runs along)
            edges = ((v_ax, 0, u_ax), (u_ax, 1, v_ax), (v_ax, 1, u_ax), (u_ax, 0, v_ax))
            same_plane = (
                (self.face_box != b)
                & (self.face_axis == a)
                & (self.face_sign == self.face_sign[f])
                & (np.abs(self.face_coord - self.face_coord[f]) <= 1e-9)
                & ~self.face_hidden
            )
            cands = np.nonzero(same_plane)[0]
            for k, (e_ax, e_side, t_ax) in enumerate(edges):
                adjacent[f, k] = 6 * b + 2 * e_ax + e_side
                at = fhi[f, e_ax] if e_side else flo[f, e_ax]
                covered = 0.0
                for g in cands:
                    touching = abs((flo[g, e_ax] if e_side else fhi[g, e_ax]) - at) <= 1e-9
                    ov = min(fhi[f, t_ax], fhi[g, t_ax]) - max(flo[f, t_ax], flo[g, t_ax])
                    if touching and ov > 0.0:
                        lists[f][k].append(int(g))
                        covered += ov
                full[f, k] = covered >= (fhi[f, t_ax] - flo[f, t_ax]) * (1.0 - 1e-9)
        m = max([1] + [len(x) for row in lists for x in row])
        coplanar = np.full((nf, 4, m), -1, dtype=int)
        for f in range(nf):
            for k in range(4):
                coplanar[f, k, : len(lists[f][k])] = lists[f][k]
        return adjacent, coplanar, full

    def shared_edges(
        self, front: NDArray[np.bool_], position: NDArray[np.int_]
    ) -> NDArray[np.bool_]:
        """(F, 4) True where a face's edge is continued by surfaces all drawn after it.

        ``front``: faces facing the camera (``front_faces``); ``position``: each face's
        place in the drawing sequence (-1 for faces not drawn). Such an edge need not
        be inset: whatever the face's fill spills over it is painted over.
        """
        if self.n_faces == 0:
            return np.zeros((0, 4), dtype=bool)
        own = position[:, None]
        adj = self.edge_adjacent
        around_corner = front[adj] & (position[adj] > own)
        cop = self.edge_coplanar
        later = np.where(cop >= 0, position[np.maximum(cop, 0)] > own[..., None], True)
        in_plane = self.edge_coplanar_full & np.all(later, axis=-1)
        shared: NDArray[np.bool_] = around_corner | in_plane
        return shared

    def _separating_planes(
        self,
    ) -> tuple[
        NDArray[np.int_], NDArray[np.int_], NDArray[np.int_], NDArray[np.float64], NDArray[np.bool_]
    ]:
        """For each pair of boxes i < j (in order): an axis-aligned plane x[axis] = s between
        them, and whether i is on its low side. All pairs at once (the scene's limits keep
        them below 26 k); the plane is the widest gap, the first in the order axis 0, 1, 2
        and on each axis "i below j" before "j below i"."""
        nb = self.n_boxes
        i, j = np.triu_indices(nb, k=1)
        gaps = np.empty((len(i), 6))
        gaps[:, 0::2] = self.lo[j] - self.hi[i]  # i below j on axis a
        gaps[:, 1::2] = self.lo[i] - self.hi[j]  # j below i
        best = np.argmax(gaps, axis=1)  # the first of the widest
        width = gaps[np.arange(len(i)), best]
        keep = width >= 0.0  # overlapping boxes are refused by the scene loader
        i, j, best, width = i[keep], j[keep], best[keep], width[keep]
        axis = best // 2
        i_low = best % 2 == 0
        below = np.where(i_low, i, j)  # the box whose high face the gap starts at
        s = self.hi[below, axis] + width / 2.0
        return i, j, axis, s, i_low

    def front_faces(self, centre_ned_m: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Mask of the faces that face a camera at ``centre_ned_m`` and can be seen at all."""
        if self.n_faces == 0:
            return np.zeros(0, dtype=bool)
        cam_coord = centre_ned_m[self.face_axis]
        front: NDArray[np.bool_] = (
            self.face_sign * (cam_coord - self.face_coord) > 0.0
        ) & ~self.face_hidden
        return front

    def order(self, centre_ned_m: NDArray[np.float64]) -> list[int]:
        """Box indices back to front for a camera at ``centre_ned_m`` (painter's order).

        For each pair, the box on the far side of its separating plane cannot hide
        the other, so it is drawn first; a topological sort of these constraints
        is the order (cached per pattern of plane sides).
        """
        nb = self.n_boxes
        if len(self._pair_i) == 0:
            return list(range(nb))
        high = centre_ned_m[self._pair_axis] > self._pair_s
        i_first = high == self._pair_ilow
        key = np.packbits(i_first).tobytes()
        cached = self._order_cache.get(key)
        if cached is not None:
            return cached
        first = np.where(i_first, self._pair_i, self._pair_j)
        then = np.where(i_first, self._pair_j, self._pair_i)
        by_first = np.argsort(first, kind="stable")  # each box's successors in pair order
        bounds = np.searchsorted(first[by_first], np.arange(nb + 1))
        then_sorted = then[by_first].tolist()
        succ = [then_sorted[bounds[k] : bounds[k + 1]] for k in range(nb)]
        indeg = np.bincount(then, minlength=nb).tolist()
        dist = np.linalg.norm((self.lo + self.hi) / 2 - centre_ned_m, axis=1)
        remaining = set(range(nb))
        ready = [k for k in range(nb) if indeg[k] == 0]
        order: list[int] = []
        while remaining:
            if not ready:  # a constraint cycle (not possible in the default scenes)
                k = max(remaining, key=lambda k: dist[k])
                ready = [k]
            ready.sort(key=lambda k: -dist[k])
            k = ready.pop(0)
            if k not in remaining:
                continue
            remaining.discard(k)
            order.append(k)
            for b in succ[k]:
                indeg[b] -= 1
                if indeg[b] == 0 and b in remaining:
                    ready.append(b)
        if len(self._order_cache) > 4096:
            self._order_cache.clear()
        self._order_cache[key] = order
        return order


@functools.lru_cache(maxsize=32)
def solids_of(scene: Scene) -> SceneSolids:
    """The (cached) solids of a scene."""
    return SceneSolids(scene)
