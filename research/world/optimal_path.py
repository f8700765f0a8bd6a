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

Complexity for N discs: O(N^2) candidate segments (4 bitangents per pair,
2 tangents from start and goal per disc), each tested against all N discs:
O(N^3) time in numpy, in chunks of O(N^2) memory. A tangent point is tested
only against the discs that cut its own circle, O(N^2 k) for k such discs a
circle. Then A* (Dijkstra with the straight-line heuristic) in O(E log V),
E = O(N^2). For scale (median of 5 runs): 0.16 s for
six walls of 284 discs, 0.28 s for 300 random discs, 0.85 s for one straight
wall of 300 discs (the worst case seen: all its O(N^2) collinear bitangents
along the wall's sides are free edges, so A* has many to relax).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

TOL = 1e-9  # [m] inside means distance < radius - TOL (see the module docstring)
_CHUNK = 1 << 20  # elements per (rows, discs) block of the segment test: ~8 MB a float array
_TWO_PI = 2.0 * math.pi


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


def _segments_free(p: np.ndarray, q: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """(M,) True where segment p -> q (each (M, 2)) enters no open disc.

    Distance from each centre to the segment >= radius - TOL; the two discs
    a bitangent touches are included, their distance being the radius.
    Discs go a spatially compact block at a time: a block is tested only
    against the segments still free whose bounding box meets the block's,
    so a blocked segment drops out early and a free one meets only the
    blocks near it (measured on 300 discs: 5x faster on a straight wall,
    3x on random discs, than every segment against every disc).
    """
    limit2 = np.square(radii - TOL)
    free = np.ones(len(p), dtype=bool)
    d = q - p
    l2 = np.sum(d * d, axis=1)
    inv_l2 = 1.0 / np.where(l2 > 0.0, l2, 1.0)
    lo, hi = np.minimum(p, q), np.maximum(p, q)
    for block in _disc_blocks(centers, radii):
        b_lo = np.min(centers[block] - radii[block, None], axis=0)
        b_hi = np.max(centers[block] + radii[block, None], axis=0)
        near = free & np.all(lo < b_hi, axis=1) & np.all(hi > b_lo, axis=1)
        rows_all = np.flatnonzero(near)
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


def _bitangents(centers: np.ndarray, radii: np.ndarray):
    """Outer and inner bitangent segments of every circle pair i < j.

    Outer ones exist when neither circle lies inside the other; inner ones
    when the discs do not overlap (or touch, within TOL). Returns endpoints
    a, b (M, 2), their circles ci, cj (M,) and angles ai, aj (M,) [rad].
    """
    i, j = np.triu_indices(len(radii), k=1)
    delta = centers[j] - centers[i]
    dist = np.hypot(delta[:, 0], delta[:, 1])
    phi = np.arctan2(delta[:, 1], delta[:, 0])
    safe = np.where(dist > 0.0, dist, 1.0)
    ri, rj = radii[i], radii[j]

    outer = dist > np.abs(ri - rj)
    beta_o = np.arccos(np.clip((ri - rj) / safe, -1.0, 1.0))
    inner = dist >= ri + rj - TOL
    beta_i = np.arccos(np.clip((ri + rj) / safe, -1.0, 1.0))

    ci, cj, ai, aj = [], [], [], []
    for keep, angle, flip in (
        (outer, phi + beta_o, 0.0),
        (outer, phi - beta_o, 0.0),
        (inner, phi + beta_i, math.pi),
        (inner, phi - beta_i, math.pi),
    ):
        ci.append(i[keep])
        cj.append(j[keep])
        ai.append(angle[keep])
        aj.append(angle[keep] + flip)
    ci, cj, ai, aj = (np.concatenate(x) for x in (ci, cj, ai, aj))
    a = centers[ci] + radii[ci, None] * _unit_at(ai)
    b = centers[cj] + radii[cj, None] * _unit_at(aj)
    return a, b, ci, cj, ai, aj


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
    """
    n = len(radii)
    i, k = np.nonzero(~np.eye(n, dtype=bool))  # sorted by i
    delta = centers[k] - centers[i]
    dist = np.hypot(delta[:, 0], delta[:, 1])
    ri, rk = radii[i], radii[k] - TOL
    cuts = (dist < ri + rk) & (dist > ri - rk)  # k meets circle i and does not sit inside it
    i, dist, ri, rk, delta = i[cuts], dist[cuts], ri[cuts], rk[cuts], delta[cuts]
    cos_gamma = (dist * dist + ri * ri - rk * rk) / np.where(dist > 0.0, 2.0 * dist * ri, 1.0)
    gamma = np.where(dist > 0.0, np.arccos(np.clip(cos_gamma, -1.0, 1.0)), math.pi)
    psi = np.arctan2(delta[:, 1], delta[:, 0])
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


def _astar(points: np.ndarray, eu: np.ndarray, ev: np.ndarray, ew: np.ndarray, source: int, target: int):
    """Shortest path on the undirected graph with nodes at ``points`` (V, 2)
    and edges (eu, ev, ew).

    A* with the straight distance to the target as heuristic: every edge is at
    least as long as the chord between its ends, so the heuristic is
    consistent and the first time the target is popped its cost is optimal.
    Returns (length, nodes, edges) along the path, or None when the target
    is unreachable.
    """
    n_nodes = len(points)
    src = np.concatenate([eu, ev])
    order = np.argsort(src, kind="stable")
    dst = np.concatenate([ev, eu])[order].tolist()
    wt = np.concatenate([ew, ew])[order].tolist()
    eid = np.tile(np.arange(len(eu)), 2)[order].tolist()
    indptr = np.searchsorted(src[order], np.arange(n_nodes + 1)).tolist()
    h = np.hypot(*(points - points[target]).T).tolist()

    dist = [math.inf] * n_nodes
    prev = [-1] * n_nodes
    prev_edge = [-1] * n_nodes
    dist[source] = 0.0
    heap = [(h[source], source)]
    while heap:
        f, node = heapq.heappop(heap)
        d = dist[node]
        if f > d + h[node]:
            continue  # a stale entry
        if node == target:
            break
        for k in range(indptr[node], indptr[node + 1]):
            other = dst[k]
            nd = d + wt[k]
            if nd < dist[other]:
                dist[other] = nd
                prev[other] = node
                prev_edge[other] = eid[k]
                heapq.heappush(heap, (nd + h[other], other))
    if math.isinf(dist[target]):
        return None
    nodes, edges = [target], []
    while nodes[-1] != source:
        edges.append(prev_edge[nodes[-1]])
        nodes.append(prev[nodes[-1]])
    return dist[target], nodes[::-1], edges[::-1]


def _check_free(name: str, point: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> None:
    """Raise ValueError naming the deepest disc that ``point`` lies inside."""
    depth = radii - np.hypot(*(point - centers).T)
    if len(depth) and depth.max() > TOL:
        k = int(np.argmax(depth))
        raise ValueError(
            f"{name} {point.tolist()} lies inside inflated obstacle {k} "
            f"(centre {centers[k].tolist()}, radius {radii[k]:.6g} m) by {depth[k]:.6g} m"
        )


def shortest_path(start, goal, centers, radii) -> ShortestPath | None:
    """The shortest collision-free path from ``start`` to ``goal``.

    start, goal (2,) [m]; centers (N, 2) [m]; radii (N,) [m], the obstacle
    radii already inflated by the robot radius. Returns None when the goal is
    unreachable (e.g. enclosed by a ring of overlapping discs). Raises
    ValueError when start or goal lies inside an inflated disc (by more than
    TOL), naming the obstacle and the depth.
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

    # Candidate segments p -> q, each ending on a circle at q (and at p for
    # the bitangents; -1 marks start and goal).
    ts, ts_circle, ts_angle = _point_tangents(s, c, r)
    tg, tg_circle, tg_angle = _point_tangents(g, c, r)
    ba, bb, ba_circle, bb_circle, ba_angle, bb_angle = _bitangents(c, r)
    p = np.concatenate([np.broadcast_to(s, ts.shape), np.broadcast_to(g, tg.shape), ba])
    q = np.concatenate([ts, tg, bb])
    p_circle = np.concatenate([np.full(len(ts) + len(tg), -1), ba_circle])
    p_angle = np.concatenate([np.zeros(len(ts) + len(tg)), ba_angle])
    q_circle = np.concatenate([ts_circle, tg_circle, bb_circle])
    q_angle = np.concatenate([ts_angle, tg_angle, bb_angle])
    p_end = np.concatenate([np.zeros(len(ts), int), np.ones(len(tg), int), np.full(len(ba), -1)])

    # Dropping the segments with an end inside another disc changes nothing
    # (their own test would fail) but spares the costly segment test.
    covered = _covered_intervals(c, r)
    alive = _on_circle_free(q_circle, q_angle, covered)
    on_p = p_circle >= 0
    alive[on_p] &= _on_circle_free(p_circle[on_p], p_angle[on_p], covered)
    keep = np.flatnonzero(alive)
    keep = keep[_segments_free(p[keep], q[keep], c, r)]
    p, q, p_circle, p_angle, q_circle, q_angle, p_end = (
        x[keep] for x in (p, q, p_circle, p_angle, q_circle, q_angle, p_end)
    )

    # Nodes: 0 start, 1 goal, then the circle ends of the free segments (a
    # tangent point that starts no free segment would only relay arcs, and
    # the arc across it is tested whole, so it is left out).
    m = len(keep)
    on_p = p_circle >= 0
    n_p = int(on_p.sum())
    points = np.concatenate([s[None], g[None], q, p[on_p]])
    circle = np.concatenate([[-1, -1], q_circle, p_circle[on_p]])
    angle = np.concatenate([[0.0, 0.0], q_angle, p_angle[on_p]])
    seg_v = 2 + np.arange(m)
    seg_u = p_end.copy()
    seg_u[on_p] = 2 + m + np.arange(n_p)
    seg_w = np.hypot(*(q - p).T)

    arc_u, arc_v, arc_start, arc_span = _free_arcs(circle[2:], angle[2:], covered)
    arc_u, arc_v = arc_u + 2, arc_v + 2
    arc_w = r[circle[arc_u]] * arc_span

    found = _astar(
        points,
        np.concatenate([seg_u, arc_u]),
        np.concatenate([seg_v, arc_v]),
        np.concatenate([seg_w, arc_w]),
        0,
        1,
    )
    if found is None:
        return None
    length, nodes, edges = found

    waypoints = [points[nodes[0]]]
    for node, edge in zip(nodes[1:], edges):
        arc = edge - m
        if arc >= 0 and arc_span[arc] > math.pi:
            k = circle[arc_u[arc]]
            waypoints.append(c[k] + r[k] * _unit_at(arc_start[arc] + 0.5 * arc_span[arc]))
        point = points[node]
        if np.hypot(*(point - waypoints[-1])) > TOL:
            waypoints.append(point)
    if len(waypoints) == 1:
        waypoints.append(g)
    out = np.stack(waypoints) + start
    out[0], out[-1] = start, goal  # exactly; the last may be a tangent point within TOL of the goal
    return ShortestPath(float(length), out)
