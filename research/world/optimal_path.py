"""The exact shortest collision-free path of a disc robot among static discs.

This is the physical limit that a benchmark's path lengths are compared with.
Obstacles are discs already inflated by the robot radius (centres (N, 2) [m],
radii (N,) [m], inflated = obstacle radius + robot radius), so the robot is
a point; they may overlap (a wall is a chain of overlapping discs). Free space
is the plane minus the union of the open inflated discs: touching a boundary
is allowed.

Method: the tangent (visibility) graph, e.g. LaValle, *Planning Algorithms*
(2006), Sec. 6.2.4, and Chen & Wang, "Computing shortest paths among curved
obstacles in the plane", ACM Trans. Algorithms (2015). A shortest path is taut:
straight segments tangent to the discs at both ends (or ending at start or
goal), joined by arcs of the disc boundaries. So the nodes are start, goal,
the tangent points from start and goal to every circle and the outer and
inner bitangent points of every circle pair, minus the points inside another
disc; the edges are the tangent segments that enter no disc, and the arcs
between angular neighbours on one circle that no other disc covers. Dijkstra
on that graph (as A*, with the straight distance to the goal as heuristic)
gives the exact length up to rounding, not a grid estimate.

Tolerance: a point is inside disc k when its distance to the centre is below
``radii[k] - TOL`` with ``TOL = 1e-9`` m, for points, segments and arcs alike,
so that a segment tangent to a disc (distance = radius up to rounding) counts
as free, and so does a gap of exactly zero between two touching discs. The
path may therefore graze a disc by up to 1e-9 m; that errs on the short side.

Why a lower bound: the path is the shortest over all collision-free curves,
so a robot that reaches the goal without collision travelled at least this
far. There are no workspace bounds: walls of the workspace only remove paths,
so ignoring them can only shorten the optimum, and the bound stays valid
(it is exact when the optimum stays inside the workspace, which it does
whenever the workspace is convex and holds start, goal and all discs: the
path lies in the convex hull of those).

The graph is built lazily (``_TangentGraph``): a circle's candidate
segments, to every circle not yet expanded, are made and tested only when
A* first pops a node on it, so memory holds the free edges found, never
the O(N^2) candidates, and circles A* never reaches cost nothing. Two
exact savings keep the edges few: a candidate is first tested against the
16 discs nearest each of its ends, which block most long ones at once;
and a segment that touches a third circle between its ends is dropped,
since the two tangent segments through that touching point are in the
graph too and as long (``_near_keep``): a straight wall of N discs keeps
O(N) edges instead of its O(N^2) collinear bitangents.

Complexity for N discs: O(N) candidates per expanded circle, each tested
against the discs near its bounding box; O(N^2) time when A* expands every
circle (an enclosed goal, or start and goal at opposite corners of a
clutter), O(N) memory plus the free edges. The free edges are bounded by
``max_edges`` (MAX_EDGES, ~0.8 GB at the limit), which only a scene of many
discs in view of one another reaches; past it GraphTooLarge
(``sim.path_bound_max_edges`` in a run). What this costs on large scenes:
docs/reference.md, "Limits".
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

TOL = 1e-9  # [m] inside means distance < radius - TOL (see the module docstring)
_CHUNK = 1 << 20  # elements per (rows, discs) block of the segment test: ~8 MB a float array
_TWO_PI = 2.0 * math.pi
_NEAR = 16  # [discs] neighbours of each end a candidate segment is first tested against (``_near_keep``)
# [m] a touch closer than this to a segment's end is not taken as making it
# redundant: there the two circles nearly meet and the split would be degenerate
GRAZE = 1e-6
MAX_EDGES = 1_000_000  # [edges] the default budget of ``shortest_path``: ~0.8 GB at the limit (module docstring)


@dataclass(frozen=True)
class ShortestPath:
    """The shortest path from start to goal.

    ``waypoints`` (K, 2) [m] run start, tangent points..., goal. Two
    consecutive waypoints on the same circle are joined by the minor arc of
    that circle (an arc longer than a half turn carries its midpoint as an
    extra waypoint, so the minor arc is never ambiguous); any other two are
    joined by a straight segment. ``length`` [m] is the length of that curve,
    arcs included, so it exceeds the polyline length of ``waypoints``.
    """

    length: float  # [m]
    waypoints: np.ndarray  # (K, 2) [m]


def _unit_at(angle: np.ndarray) -> np.ndarray:
    """Unit vectors (..., 2) at ``angle`` (...) [rad]."""
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def _disc_blocks(centers: np.ndarray, radii: np.ndarray, size: int = 16) -> list[np.ndarray]:
    """The disc indices split into spatially compact blocks of at most
    ``size``: halve at the median along the longer extent, recursively (a
    kd-tree's leaves)."""
    def split(idx: np.ndarray) -> list[np.ndarray]:
        if len(idx) <= size:
            return [idx]
        extent = np.ptp(centers[idx], axis=0)
        idx = idx[np.argsort(centers[idx, int(np.argmax(extent))], kind="stable")]
        half = len(idx) // 2
        return split(idx[:half]) + split(idx[half:])

    return split(np.arange(len(radii))) if len(radii) else []


def _block_boxes(centers: np.ndarray, radii: np.ndarray, blocks: list[np.ndarray]):
    """The bounding boxes (B, 2) lo, hi [m] of each block's discs."""
    if not blocks:
        return np.empty((0, 2)), np.empty((0, 2))
    lo = np.stack([np.min(centers[b] - radii[b, None], axis=0) for b in blocks])
    hi = np.stack([np.max(centers[b] + radii[b, None], axis=0) for b in blocks])
    return lo, hi


def _segments_free(p: np.ndarray, q: np.ndarray, centers: np.ndarray, radii: np.ndarray, blocks=None) -> np.ndarray:
    """(M,) True where segment p -> q (each (M, 2)) enters no open disc.

    Distance from each centre to the segment >= radius - TOL; the two discs
    a bitangent touches are included, their distance being the radius.
    Discs go a spatially compact block at a time (``blocks``: the indices
    of ``_disc_blocks`` and their ``_block_boxes``, made here when None): a
    block is tested only against the segments still free whose bounding box
    meets the block's, so a blocked segment drops out early and a free one
    meets only the blocks near it, instead of every segment against every disc.
    """
    if blocks is None:
        idx = _disc_blocks(centers, radii)
        blocks = (idx, *_block_boxes(centers, radii, idx))
    limit2 = np.square(radii - TOL)
    free = np.ones(len(p), dtype=bool)
    d = q - p
    l2 = np.sum(d * d, axis=1)
    inv_l2 = 1.0 / np.where(l2 > 0.0, l2, 1.0)
    lo, hi = np.minimum(p, q), np.maximum(p, q)
    for k, block in enumerate(blocks[0]):
        b_lo, b_hi = blocks[1][k], blocks[2][k]
        near = free & np.all(lo < b_hi, axis=1) & np.all(hi > b_lo, axis=1)
        rows_all = np.flatnonzero(near)
        if not len(rows_all):
            continue
        cx, cy, lim = centers[None, block, 0], centers[None, block, 1], limit2[None, block]
        step = max(1, _CHUNK // len(block))
        for a in range(0, len(rows_all), step):
            rows = rows_all[a : a + step]
            dx, dy = d[rows, 0:1], d[rows, 1:2]
            wx = cx - p[rows, 0:1]
            wy = cy - p[rows, 1:2]
            t = np.clip((wx * dx + wy * dy) * inv_l2[rows, None], 0.0, 1.0)
            ex = wx - t * dx
            ey = wy - t * dy
            free[rows] = np.all(ex * ex + ey * ey >= lim, axis=1)
    return free


def _block_neighbours(centers: np.ndarray, radii: np.ndarray, size: int = 64):
    """Pairs (rows, cols) of disc indices: each block of ``_disc_blocks``
    with every disc of the blocks whose bounding boxes (discs included)
    meet its own, itself included. Two discs that meet are always in one
    such pair."""
    blocks = _disc_blocks(centers, radii, size)
    lo, hi = _block_boxes(centers, radii, blocks)
    for b, rows in enumerate(blocks):
        meet = np.flatnonzero(np.all(lo <= hi[b], axis=1) & np.all(hi >= lo[b], axis=1))
        yield rows, np.concatenate([blocks[m] for m in meet])


def _nearest(centers: np.ndarray, radii: np.ndarray, k: int) -> np.ndarray:
    """(N, k) discs near each disc, nearest first by |c_i - c_m| - r_m, the
    disc itself excluded (padded with it when fewer are at hand): the k
    nearest among its block and the blocks that meet it, so not always the
    k nearest of all. ``_near_keep`` needs no more: any disc may rule a
    candidate out, the nearest ones only do it most often."""
    n = len(radii)
    out = np.empty((n, k), dtype=np.int64)
    for rows, cols in _block_neighbours(centers, radii):
        gap = np.hypot(centers[None, cols, 0] - centers[rows, None, 0], centers[None, cols, 1] - centers[rows, None, 1])
        gap -= radii[None, cols]
        gap[rows[:, None] == cols[None, :]] = np.inf
        order = np.argsort(gap, axis=1, kind="stable")[:, :k]
        pick = np.where(np.isinf(np.take_along_axis(gap, order, axis=1)), rows[:, None], cols[order])
        pad = np.repeat(rows[:, None], k - pick.shape[1], axis=1)  # itself: skipped as an end circle
        out[rows] = np.concatenate([pick, pad], axis=1)
    return out


def _near_keep(p, q, ends, near, centers, radii) -> np.ndarray:
    """(M,) False where a disc near an end of segment p -> q (each (M, 2))
    rules it out, before the full test of ``_segments_free``:

    - it enters that disc: blocked (the same test, on a few discs);
    - it touches that disc's circle (distance within TOL of the radius) at
      a point t more than GRAZE of its length from both ends: redundant.
      The parts p -> t and t -> q are tangent segments of the graph too,
      joined at t by an arc of length zero, so the path through t is as
      long and the graph's shortest path does not change. This is what
      keeps a straight wall of N discs at O(N) edges: the bitangent along
      its side from disc i to disc j touches every disc in between, and of
      the O(N^2) such bitangents only those of neighbours are kept.

    ends: the circles of the segments' ends (list of (M,) arrays, -1 for
    start or goal); near: ``_nearest``'s table. The end circles themselves
    are skipped (a bitangent touches them).
    """
    keep = np.ones(len(p), dtype=bool)
    px, py = p[:, 0], p[:, 1]
    dx, dy = q[:, 0] - px, q[:, 1] - py
    l2 = dx * dx + dy * dy
    inv_l2 = 1.0 / np.where(l2 > 0.0, l2, 1.0)
    length = np.sqrt(l2)
    lo, hi = np.square(radii - TOL), np.square(radii + TOL)
    for e in ends:
        for col in range(near.shape[1]):
            rows = np.flatnonzero(keep & (e >= 0))
            if not len(rows):
                break
            k = near[e[rows], col]
            wx, wy = centers[k, 0] - px[rows], centers[k, 1] - py[rows]
            ddx, ddy = dx[rows], dy[rows]
            t = np.clip((wx * ddx + wy * ddy) * inv_l2[rows], 0.0, 1.0)
            gx, gy = wx - t * ddx, wy - t * ddy
            dist2 = gx * gx + gy * gy
            along, total = t * length[rows], length[rows]
            out = (dist2 < lo[k]) | ((dist2 < hi[k]) & (along > GRAZE) & (total - along > GRAZE))
            for other in ends:
                out &= k != other[rows]  # the end circles themselves: a bitangent touches them
            keep[rows[out]] = False
    return keep


def _point_tangents(point: np.ndarray, centers: np.ndarray, radii: np.ndarray):
    """The two tangent points from ``point`` (2,) to every circle.

    Returns positions (2N, 2) [m], circle index (2N,), angle on the circle
    (2N,) [rad]. A point on a circle is its own (double) tangent point.
    """
    v = point - centers
    dist = np.hypot(v[:, 0], v[:, 1])
    toward = np.arctan2(v[:, 1], v[:, 0])
    half = np.arccos(np.clip(radii / np.where(dist > 0.0, dist, 1.0), -1.0, 1.0))
    angles = np.concatenate([toward + half, toward - half])
    circle = np.tile(np.arange(len(radii)), 2)
    return centers[circle] + radii[circle, None] * _unit_at(angles), circle, angles


def _bitangents(a: np.ndarray, b: np.ndarray, centers: np.ndarray, radii: np.ndarray):
    """Outer and inner bitangent segments of the circle pairs (a, b), a < b.

    Outer ones exist when neither circle lies inside the other; inner ones
    when the discs do not overlap (or touch, within TOL). Returns endpoints
    pa on circle a, pb on circle b (M, 2), the pair's row in (a, b) (M,) and
    the angles on a and on b (M,) [rad]. The same pair always gives the same
    floats, whichever circle asks: the search relies on that.
    """
    delta = centers[b] - centers[a]
    dist = np.hypot(delta[:, 0], delta[:, 1])
    phi = np.arctan2(delta[:, 1], delta[:, 0])
    safe = np.where(dist > 0.0, dist, 1.0)
    ra, rb = radii[a], radii[b]

    outer = dist > np.abs(ra - rb)
    beta_o = np.arccos(np.clip((ra - rb) / safe, -1.0, 1.0))
    inner = dist >= ra + rb - TOL
    beta_i = np.arccos(np.clip((ra + rb) / safe, -1.0, 1.0))

    row, aa, ab = [], [], []
    for keep, angle, flip in (
        (outer, phi + beta_o, 0.0),
        (outer, phi - beta_o, 0.0),
        (inner, phi + beta_i, math.pi),
        (inner, phi - beta_i, math.pi),
    ):
        row.append(np.flatnonzero(keep))
        aa.append(angle[keep])
        ab.append(angle[keep] + flip)
    row, aa, ab = (np.concatenate(x) for x in (row, aa, ab))
    pa = centers[a[row]] + radii[a[row], None] * _unit_at(aa)
    pb = centers[b[row]] + radii[b[row], None] * _unit_at(ab)
    return pa, pb, row, aa, ab


@dataclass(frozen=True)
class Covered:
    """The angular intervals of the circles lying inside other open discs.

    Interval p lies on circle ``circle[p]``, centred at angle ``psi[p]``
    [rad] with half-width ``gamma[p]`` [rad] in (0, pi] (pi: the whole circle
    lies inside the other disc). Sorted by circle; circle i owns intervals
    ``offsets[i] : offsets[i] + counts[i]``.
    """

    circle: np.ndarray
    psi: np.ndarray
    gamma: np.ndarray
    counts: np.ndarray
    offsets: np.ndarray


def _covered_intervals(centers: np.ndarray, radii: np.ndarray) -> Covered:
    """Where circle i runs inside open disc k (shrunk by TOL), for all i != k.

    The law of cosines in the triangle of the two centres and a crossing
    point gives the half-width; pairs that do not cross give no interval.
    Only discs whose bounding boxes meet can cross, so each spatial block
    of discs is compared with the blocks whose boxes meet its own
    (``_block_neighbours``): O(N) time and memory for discs of similar size.
    """
    n = len(radii)
    parts = []
    for rows, cols in _block_neighbours(centers, radii):
        dx = centers[None, cols, 0] - centers[rows, None, 0]
        dy = centers[None, cols, 1] - centers[rows, None, 1]
        dist = np.hypot(dx, dy)
        ri, rk = radii[rows, None], radii[None, cols] - TOL
        cuts = (dist < ri + rk) & (dist > ri - rk) & (rows[:, None] != cols[None, :])  # k meets circle i, not inside it
        a, b = np.nonzero(cuts)
        parts.append((rows[a], cols[b], dist[a, b], dx[a, b], dy[a, b]))
    i, k, dist, dx, dy = (np.concatenate([p[m] for p in parts]) if parts else np.empty(0) for m in range(5))
    order = np.lexsort((k, i))  # by circle i: ``Covered``'s layout
    i, k, dist, dx, dy = (v[order] for v in (i, k, dist, dx, dy))
    i, k = i.astype(np.int64), k.astype(np.int64)
    ri, rk = radii[i], radii[k] - TOL
    cos_gamma = (dist * dist + ri * ri - rk * rk) / np.where(dist > 0.0, 2.0 * dist * ri, 1.0)
    gamma = np.where(dist > 0.0, np.arccos(np.clip(cos_gamma, -1.0, 1.0)), math.pi)
    psi = np.arctan2(dy, dx)
    counts = np.bincount(i, minlength=n)
    return Covered(i, psi, gamma, counts, np.cumsum(counts) - counts)


def _join(circle: np.ndarray, covered: Covered) -> tuple[np.ndarray, np.ndarray]:
    """Every (interval, item) pair whose covered interval lies on the item's
    circle: indices into ``covered`` and into ``circle`` (M,)."""
    per_item = covered.counts[circle]
    item = np.repeat(np.arange(len(circle)), per_item)
    rank = np.arange(len(item)) - np.repeat(np.cumsum(per_item) - per_item, per_item)
    return np.repeat(covered.offsets[circle], per_item) + rank, item


def _on_circle_free(circle: np.ndarray, angle: np.ndarray, covered: Covered) -> np.ndarray:
    """(M,) True where the point of circle ``circle`` at ``angle`` [rad] lies
    in no other open disc.

    Only the discs that cut a point's own circle can contain it, so this is a
    join on those few discs instead of an (M, N) distance test.
    """
    interval, item = _join(circle, covered)
    off = np.abs(np.mod(angle[item] - covered.psi[interval] + math.pi, _TWO_PI) - math.pi)
    inside = np.zeros(len(circle), dtype=bool)
    inside[item[off < covered.gamma[interval]]] = True
    return ~inside


def _free_arcs(circle: np.ndarray, angle: np.ndarray, covered: Covered):
    """Arcs between angular neighbours among the tangent points on each circle.

    ``circle`` (M,), ``angle`` (M,) [rad] of the tangent points. Returns
    point pairs u, v (A,) (indices into the inputs), the counter-clockwise
    start angle at u (A,) and the span (A,) [rad] of each arc from u to v
    that no other disc covers. An interval (psi - gamma, psi + gamma) meets
    the arc [start, start + span] when, measured from start, it begins
    before the arc ends or wraps past 2 pi.
    """
    if not len(circle):
        empty = np.empty(0)
        return empty.astype(int), empty.astype(int), empty, empty
    angle = np.mod(angle, _TWO_PI)  # tangent angles come as phi +- beta, anywhere in (-2 pi, 3 pi)
    order = np.lexsort((angle, circle))
    cs, ang = circle[order], angle[order]
    idx = np.arange(len(cs))
    new_group = np.r_[True, cs[1:] != cs[:-1]]
    group_start = np.maximum.accumulate(np.where(new_group, idx, 0))
    nxt = np.where(np.r_[new_group[1:], True], group_start, idx + 1)
    u, v = idx[nxt != idx], nxt[nxt != idx]  # a lone tangent point has no arc
    start = ang[u]
    span = np.mod(ang[v] - start, _TWO_PI)

    interval, arc = _join(cs[u], covered)
    t = np.mod(covered.psi[interval] - start[arc], _TWO_PI)
    gamma = covered.gamma[interval]
    blocked = np.zeros(len(u), dtype=bool)
    blocked[arc[(t - gamma < span[arc]) | (t + gamma > _TWO_PI)]] = True
    free = ~blocked
    return order[u[free]], order[v[free]], start[free], span[free]


class GraphTooLarge(ValueError):
    """The tangent graph needs more edges than the budget allows."""


class _TangentGraph:
    """The tangent graph of the module docstring, built one circle at a time,
    when A* first pops a node on it (``expand``).

    Expanding circle x finds the free segments between x and every circle
    not expanded yet (those to an expanded one were found when it was), and
    with them every node on x: so x's arcs, between angular neighbours, are
    final, and so are the edges of its nodes. Each pair is thus computed
    once; its two end nodes are made then. Memory is the nodes and edges
    found, O(_CHUNK) for the rest; time is O(N) candidates per expanded
    circle. ``max_edges`` bounds the edges: past it, GraphTooLarge.
    """

    def __init__(self, s: np.ndarray, g: np.ndarray, c: np.ndarray, r: np.ndarray, max_edges: int):
        self.g, self.c, self.r, self.max_edges = g, c, r, max_edges
        n = len(r)
        self.covered = _covered_intervals(c, r)
        self.near = _nearest(c, r, _NEAR)
        # blocks of about sqrt(N) discs: few enough that the per-block loop
        # of ``_segments_free`` stays short for each circle's candidates
        idx = _disc_blocks(c, r, max(16, int(math.sqrt(n))))
        self.blocks = (idx, *_block_boxes(c, r, idx))
        self.expanded = np.zeros(n, dtype=bool)
        self.pending: list[list[tuple[int, int, float]]] = [[] for _ in range(n)]  # (node on x, other, length)
        self.n_edges = 0
        # nodes: 0 start, 1 goal, then the circle ends of free segments
        self.xy: list[np.ndarray] = [s[None], g[None]]
        self.circle: list[int] = [-1, -1]
        self.angle: list[float] = [0.0, 0.0]
        self.h: list[float] = [float(np.hypot(*g)), 0.0]
        self.adj: dict[int, list[tuple[int, float, float]]] = {}  # node -> (other, length, signed arc span or 0)
        start_edges = self._tangents(s, 0)
        self._tangents(g, 1)
        self.adj[0] = [(node, w, 0.0) for node, w in start_edges]

    def _new_nodes(self, xy: np.ndarray, circle: np.ndarray, angle: np.ndarray) -> np.ndarray:
        first = len(self.circle)
        self.xy.append(xy)
        self.circle.extend(circle.tolist())
        self.angle.extend(angle.tolist())
        self.h.extend(np.hypot(*(xy - self.g).T).tolist())
        return first + np.arange(len(circle))

    def _count(self, edges: int) -> None:
        self.n_edges += edges
        if self.n_edges > self.max_edges:
            raise GraphTooLarge(
                f"the exact shortest path needs more than {self.max_edges} tangent-graph edges "
                f"({len(self.r)} discs, many of them in view of one another); "
                f"sim.path_bound_max_edges raises the budget"
            )

    def _tangents(self, point: np.ndarray, node: int) -> list[tuple[int, float]]:
        """The free tangent segments from start or goal (``node`` 0 or 1) to every circle."""
        q, circle, angle = _point_tangents(point, self.c, self.r)
        keep = np.flatnonzero(_on_circle_free(circle, angle, self.covered))
        p = np.broadcast_to(point, q[keep].shape)
        ends = [np.full(len(keep), -1), circle[keep]]
        keep = keep[_near_keep(p, q[keep], ends, self.near, self.c, self.r)]
        keep = keep[_segments_free(np.broadcast_to(point, q[keep].shape), q[keep], self.c, self.r, self.blocks)]
        self._count(len(keep))
        nodes = self._new_nodes(q[keep], circle[keep], angle[keep])
        w = np.hypot(*(q[keep] - point).T)
        for x, v, length in zip(circle[keep].tolist(), nodes.tolist(), w.tolist()):
            self.pending[x].append((v, node, length))
        return list(zip(nodes.tolist(), w.tolist()))

    def expand(self, x: int) -> None:
        """Find every node and edge on circle x (see the class docstring)."""
        c, r = self.c, self.r
        self.expanded[x] = True
        others = np.flatnonzero(~self.expanded)
        a, b = np.minimum(x, others), np.maximum(x, others)
        pa, pb, row, ang_a, ang_b = _bitangents(a, b, c, r)
        ca, cb = a[row], b[row]
        keep = _on_circle_free(ca, ang_a, self.covered) & _on_circle_free(cb, ang_b, self.covered)
        keep = np.flatnonzero(keep)
        keep = keep[_near_keep(pa[keep], pb[keep], [ca[keep], cb[keep]], self.near, c, r)]
        keep = keep[_segments_free(pa[keep], pb[keep], c, r, self.blocks)]
        self._count(len(keep))
        pa, pb, ca, cb, ang_a, ang_b = (v[keep] for v in (pa, pb, ca, cb, ang_a, ang_b))
        node_a = self._new_nodes(pa, ca, ang_a)
        node_b = self._new_nodes(pb, cb, ang_b)
        x_is_a = ca == x
        mine = np.where(x_is_a, node_a, node_b)
        theirs = np.where(x_is_a, node_b, node_a)
        other_circle = np.where(x_is_a, cb, ca)
        w = np.hypot(*(pb - pa).T)
        for y, v, u, length in zip(other_circle.tolist(), theirs.tolist(), mine.tolist(), w.tolist()):
            self.pending[y].append((v, u, length))

        found = self.pending[x] + list(zip(mine.tolist(), theirs.tolist(), w.tolist()))
        self.pending[x] = []
        nodes = sorted({u for u, _, _ in found})
        adj = {u: [] for u in nodes}
        for u, v, length in found:
            adj[u].append((v, length, 0.0))
        node_arr = np.array(nodes, dtype=np.int64)
        angles = np.array([self.angle[u] for u in nodes])
        arc_u, arc_v, _, span = _free_arcs(np.full(len(nodes), x), angles, self.covered)
        self._count(len(arc_u))
        for u, v, s in zip(node_arr[arc_u].tolist(), node_arr[arc_v].tolist(), span.tolist()):
            adj[u].append((v, r[x] * s, s))  # counter-clockwise from u to v
            adj[v].append((u, r[x] * s, -s))
        self.adj.update(adj)

    def point(self, node: int) -> np.ndarray:
        """The position (2,) [m] of ``node``."""
        if len(self.xy) > 1:  # the chunks of every expansion, joined once the search is over
            self.xy = [np.concatenate(self.xy)]
        return self.xy[0][node]


def _astar(graph: _TangentGraph, source: int = 0, target: int = 1):
    """Shortest path from start to goal on the tangent graph, expanding each
    circle when a node on it is first popped.

    A* with the straight distance to the goal as heuristic: every edge is at
    least as long as the chord between its ends, so the heuristic is
    consistent and the first time the target is popped its cost is optimal;
    a node's edges are all known once its circle is expanded, which happens
    before they are relaxed. Returns (length, nodes, edges) along the path,
    each edge (length, signed arc span [rad], 0 for a segment), or None
    when the target is unreachable.
    """
    h, circle, expanded = graph.h, graph.circle, graph.expanded
    dist = {source: 0.0}
    prev: dict[int, tuple[int, float]] = {}
    heap = [(h[source], source)]
    while heap:
        f, node = heapq.heappop(heap)
        d = dist[node]
        if f > d + h[node]:
            continue  # a stale entry
        if node == target:
            break
        x = circle[node]
        if x >= 0 and not expanded[x]:
            graph.expand(x)
        for other, w, span in graph.adj[node]:
            nd = d + w
            if nd < dist.get(other, math.inf):
                dist[other] = nd
                prev[other] = (node, span)
                heapq.heappush(heap, (nd + h[other], other))
    if target not in dist:
        return None
    nodes, spans = [target], []
    while nodes[-1] != source:
        node, span = prev[nodes[-1]]
        spans.append(span)
        nodes.append(node)
    return dist[target], nodes[::-1], spans[::-1]


def _check_free(name: str, point: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> None:
    """Raise ValueError naming the deepest disc that ``point`` lies inside."""
    depth = radii - np.hypot(*(point - centers).T)
    if len(depth) and depth.max() > TOL:
        k = int(np.argmax(depth))
        raise ValueError(
            f"{name} {point.tolist()} lies inside inflated obstacle {k} "
            f"(centre {centers[k].tolist()}, radius {radii[k]:.6g} m) by {depth[k]:.6g} m"
        )


def shortest_path(start, goal, centers, radii, max_edges: int | None = None) -> ShortestPath | None:
    """The shortest collision-free path from ``start`` to ``goal``.

    start, goal (2,) [m]; centers (N, 2) [m]; radii (N,) [m], the obstacle
    radii already inflated by the robot radius. Returns None when the goal is
    unreachable (e.g. enclosed by a ring of overlapping discs). Raises
    ValueError when start or goal lies inside an inflated disc (by more than
    TOL), naming the obstacle and the depth. Raises GraphTooLarge (a
    ValueError) when the tangent graph A* has to build holds more than
    ``max_edges`` edges (None: MAX_EDGES).
    """
    start = np.asarray(start, dtype=float).reshape(2)
    goal = np.asarray(goal, dtype=float).reshape(2)
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if len(radii) != len(centers):
        raise ValueError(f"centers has {len(centers)} rows but radii has {len(radii)} entries")
    if not (np.all(np.isfinite(start)) and np.all(np.isfinite(goal))):
        raise ValueError(f"start and goal must be finite, got {start.tolist()} and {goal.tolist()}")
    if not (np.all(np.isfinite(centers)) and np.all(np.isfinite(radii))):
        raise ValueError("centers and radii must be finite")
    if np.any(radii < 0.0):
        raise ValueError(f"radii must be >= 0, got {radii.min():.6g} at obstacle {int(np.argmin(radii))}")
    _check_free("start", start, centers, radii)
    _check_free("goal", goal, centers, radii)
    index = np.flatnonzero(radii > TOL)  # a disc no larger than TOL has no interior under the tolerance
    # Work relative to the start, so that tangent points carry no rounding of
    # large absolute coordinates.
    s, g = np.zeros(2), goal - start
    c, r = centers[index] - start, radii[index]

    if _segments_free(s[None], g[None], c, r)[0]:
        return ShortestPath(float(np.hypot(*g)), np.stack([start, goal]))

    graph = _TangentGraph(s, g, c, r, MAX_EDGES if max_edges is None else max_edges)
    found = _astar(graph)
    if found is None:
        return None
    length, nodes, spans = found

    waypoints = [graph.point(nodes[0])]
    for node, prev, span in zip(nodes[1:], nodes[:-1], spans):
        if abs(span) > math.pi:  # the arc's midpoint, so that the minor arc is never ambiguous
            k = graph.circle[prev]
            waypoints.append(c[k] + r[k] * _unit_at(np.float64(graph.angle[prev] + 0.5 * span)))
        point = graph.point(node)
        if np.hypot(*(point - waypoints[-1])) > TOL:
            waypoints.append(point)
    if len(waypoints) == 1:
        waypoints.append(g)
    out = np.stack(waypoints) + start
    out[0], out[-1] = start, goal  # exactly; the last may be a tangent point within TOL of the goal
    return ShortestPath(float(length), out)
