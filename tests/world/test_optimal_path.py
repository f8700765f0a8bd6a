"""The exact shortest path among discs: hand-computed lengths, invariants, and
agreement with a brute-force grid search."""

import math

import numpy as np
import pytest

from research.world.optimal_path import ShortestPath, shortest_path

NO_DISCS = (np.empty((0, 2)), np.empty(0))


def chain(a, b, radius, spacing=0.5):
    """Centres and radii of a wall a -> b: discs no more than spacing*radius
    apart, ends included (as research.world.scenario builds walls)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(2, math.ceil(np.hypot(*(b - a)) / (spacing * radius)) + 1)
    centers = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    return centers, np.full(n, radius)


def around_one_disc(start, goal, center, r, far_side=False):
    """Length of tangent - arc - tangent around one disc, for start and goal
    outside it: on the side where they subtend less than a half turn at the
    centre, or on the far side."""
    ps, pg = np.subtract(start, center), np.subtract(goal, center)
    ds, dg = np.hypot(*ps), np.hypot(*pg)
    between = math.acos(np.dot(ps, pg) / (ds * dg))
    if far_side:
        between = 2 * math.pi - between
    arc = between - math.acos(r / ds) - math.acos(r / dg)
    return math.sqrt(ds * ds - r * r) + math.sqrt(dg * dg - r * r) + r * arc


def trace(path: ShortestPath, centers, radii, samples=200):
    """The curve the waypoints describe, sampled: consecutive points on one
    circle are joined by its minor arc, others by a segment. Returns the
    curve's length and its least clearance to the discs [m]."""
    centers, radii = np.asarray(centers, float).reshape(-1, 2), np.asarray(radii, float)
    length, pts = 0.0, [path.waypoints[:1]]
    for p, q in zip(path.waypoints[:-1], path.waypoints[1:]):
        on_p = np.abs(np.hypot(*(centers - p).T) - radii) < 1e-7
        on_both = on_p & (np.abs(np.hypot(*(centers - q).T) - radii) < 1e-7)
        s = np.linspace(0.0, 1.0, samples)[:, None]
        if on_both.any() and np.hypot(*(q - p)) > 1e-9:
            k = int(np.flatnonzero(on_both)[0])
            a0 = math.atan2(*(p - centers[k])[::-1])
            sweep = (math.atan2(*(q - centers[k])[::-1]) - a0 + math.pi) % (2 * math.pi) - math.pi  # minor arc
            angles = a0 + s[:, 0] * sweep
            pts.append(centers[k] + radii[k] * np.stack([np.cos(angles), np.sin(angles)], axis=1))
            length += radii[k] * abs(sweep)
        else:
            pts.append(p + s * (q - p))
            length += float(np.hypot(*(q - p)))
    pts = np.concatenate(pts)
    if not len(radii):
        return length, math.inf
    clearance = np.hypot(pts[:, None, 0] - centers[None, :, 0], pts[:, None, 1] - centers[None, :, 1]) - radii
    return length, float(clearance.min())


# --- hand-computed cases -----------------------------------------------------


def test_no_obstacles_is_the_straight_distance():
    path = shortest_path((1.0, 2.0), (4.0, 6.0), *NO_DISCS)
    assert path.length == pytest.approx(5.0, abs=1e-12)
    np.testing.assert_array_equal(path.waypoints, [[1.0, 2.0], [4.0, 6.0]])


@pytest.mark.parametrize("center_y", [2.0, 1.0])  # clear of the line, and touching it (allowed)
def test_an_obstacle_off_the_line_leaves_it_straight(center_y):
    path = shortest_path((-3.0, 0.0), (3.0, 0.0), [[0.0, center_y]], [1.0])
    assert path.length == pytest.approx(6.0, abs=1e-12)
    assert len(path.waypoints) == 2


@pytest.mark.parametrize("a, r", [(3.0, 1.0), (1.5, 1.2), (10.0, 0.1)])
def test_one_disc_on_the_line(a, r):
    path = shortest_path((-a, 0.0), (a, 0.0), [[0.0, 0.0]], [r])
    expected = 2 * math.sqrt(a * a - r * r) + r * (math.pi - 2 * math.acos(r / a))
    assert path.length == pytest.approx(expected, abs=1e-9)
    # start, the two tangent points (on the circle), goal
    assert len(path.waypoints) == 4
    np.testing.assert_allclose(np.hypot(*path.waypoints[1:3].T), r, atol=1e-12)


def test_two_discs_in_a_row_are_bridged_by_their_outer_bitangent():
    a, b, r = 4.0, 1.5, 1.0  # discs at (-b, 0) and (b, 0), gap 1 m between them
    path = shortest_path((-a, 0.0), (a, 0.0), [[-b, 0.0], [b, 0.0]], [r, r])
    d = a - b
    expected = 2 * math.sqrt(d * d - r * r) + 2 * r * (math.pi / 2 - math.acos(r / d)) + 2 * b
    assert path.length == pytest.approx(expected, abs=1e-9)
    # the bitangent runs along y = +-r, from the top of one disc to the other's
    np.testing.assert_allclose(np.abs(path.waypoints[2:4]), [[b, r], [b, r]], atol=1e-9)


def test_two_overlapping_discs_across_the_line_are_passed_as_one_obstacle():
    # Centres (0, +-s): the union is a peanut; the taut path wraps one disc
    # only and never enters the notch where the circles cross.
    a, s, r = 3.0, 0.5, 1.0
    path = shortest_path((-a, 0.0), (a, 0.0), [[0.0, s], [0.0, -s]], [r, r])
    assert path.length == pytest.approx(around_one_disc((-a, 0.0), (a, 0.0), (0.0, s), r, far_side=True), abs=1e-9)
    d = math.hypot(a, s)
    expected = 2 * math.sqrt(d * d - r * r) + r * (math.pi + 2 * math.atan(s / a) - 2 * math.acos(r / d))
    assert path.length == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("half, radius", [(1.0, 0.2), (7.475, 0.1)])  # 41 discs, and 300
def test_a_wall_across_the_line_is_passed_round_its_end_disc(half, radius):
    centers, radii = chain((0.0, -half), (0.0, half), radius)
    a = 2.0
    path = shortest_path((-a, 0.0), (a, 0.0), centers, radii)
    expected = around_one_disc((-a, 0.0), (a, 0.0), (0.0, half), radius, far_side=True)
    assert path.length == pytest.approx(expected, abs=1e-9)
    length, clearance = trace(path, centers, radii)
    assert length == pytest.approx(path.length, abs=1e-9)
    assert clearance >= -1e-9


@pytest.mark.parametrize("length, radius", [(4.0, 0.1), (30.0, 0.3)])
def test_a_path_along_a_wall_side_keeps_its_exact_length(length, radius):
    # Start and goal on the wall's own line, 1 m beyond its ends: the way is
    # a tangent, an arc of asin(r) to the top of the end disc, the wall's
    # side (every bitangent along it touches the discs in between, and the
    # graph keeps only those of neighbours), and the same at the other end.
    centers, radii = chain((0.0, 0.0), (length, 0.0), radius)
    path = shortest_path((-1.0, 0.0), (length + 1.0, 0.0), centers, radii)
    expected = 2 * math.sqrt(1.0 - radius**2) + 2 * radius * math.asin(radius) + length
    assert path.length == pytest.approx(expected, abs=1e-9)
    traced, clearance = trace(path, centers, radii)
    assert traced == pytest.approx(path.length, abs=1e-9)
    assert clearance >= -1e-9


def test_a_door_is_open_down_to_exactly_the_inflated_radius():
    # Two walls of inflated radius 0.3 leave a door of half-width half_gap
    # on the line y = 0: touching both jambs is allowed, a micrometre less is
    # closed and the way is round the top of a wall.
    for half_gap, open_ in ((0.35, True), (0.3, True), (0.3 - 1e-6, False), (0.25, False)):
        upper = chain((0.0, half_gap), (0.0, 3.0), 0.3)
        lower = chain((0.0, -half_gap), (0.0, -3.0), 0.3)
        centers, radii = np.concatenate([upper[0], lower[0]]), np.concatenate([upper[1], lower[1]])
        path = shortest_path((-2.0, 0.0), (2.0, 0.0), centers, radii)
        if open_:
            assert path.length == pytest.approx(4.0, abs=1e-12)
        else:
            expected = around_one_disc((-2.0, 0.0), (2.0, 0.0), (0.0, 3.0), 0.3, far_side=True)
            assert path.length == pytest.approx(expected, abs=1e-9)


def test_an_arc_longer_than_a_half_turn_carries_its_midpoint():
    # A fence sticks out of the unit disc along +x; start above it and goal
    # below it, close to the disc: the way round the disc's far side (a
    # 260 degree arc) is shorter than the way round the fence's tip.
    fence = chain((1.0, 0.0), (5.0, 0.0), 0.1)
    centers = np.concatenate([[[0.0, 0.0]], fence[0]])
    radii = np.concatenate([[1.0], fence[1]])
    start, goal = (1.2, 0.3), (1.2, -0.3)
    path = shortest_path(start, goal, centers, radii)
    d = math.hypot(1.2, 0.3)
    span = 2 * math.pi - 2 * (math.atan(0.3 / 1.2) + math.acos(1.0 / d))
    assert span > math.pi
    assert path.length == pytest.approx(2 * math.sqrt(d * d - 1.0) + span, abs=1e-9)
    assert np.min(np.hypot(*(path.waypoints - [-1.0, 0.0]).T)) < 1e-12
    length, clearance = trace(path, centers, radii)
    assert length == pytest.approx(path.length, abs=1e-9)
    assert clearance >= -1e-9


def ring(center, radius, n, disc_radius):
    angles = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    centers = np.asarray(center) + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return centers, np.full(n, disc_radius)


def test_an_enclosed_goal_or_start_is_unreachable():
    centers, radii = ring((2.0, 0.0), 1.5, 24, 0.3)  # neighbours 0.39 m apart, radius 0.3: overlapping
    assert shortest_path((-3.0, 0.0), (2.0, 0.0), centers, radii) is None
    assert shortest_path((2.0, 0.0), (-3.0, 0.0), centers, radii) is None
    # one disc removed: the ring has a gap and the goal is reachable through it
    assert shortest_path((-3.0, 0.0), (2.0, 0.0), centers[1:], radii[1:]) is not None


def test_a_start_or_goal_inside_an_inflated_disc_is_refused_with_the_obstacle_named():
    centers = [[5.0, 5.0], [-5.0, 5.0], [0.0, 0.0]]
    radii = [1.0, 1.0, 0.5]
    with pytest.raises(ValueError, match=r"start \[0\.2, 0\.0\] .* obstacle 2 .* by 0\.3 m"):
        shortest_path((0.2, 0.0), (3.0, 0.0), centers, radii)
    with pytest.raises(ValueError, match=r"goal \[-5\.5, 5\.0\] .* obstacle 1 .* by 0\.5 m"):
        shortest_path((3.0, 0.0), (-5.5, 5.0), centers, radii)


def test_a_start_on_a_disc_boundary_is_allowed():
    path = shortest_path((-1.0, 0.0), (3.0, 0.0), [[0.0, 0.0]], [1.0])
    assert path.length == pytest.approx(around_one_disc((-1.0, 0.0), (3.0, 0.0), (0.0, 0.0), 1.0), abs=1e-9)


# --- random layouts: invariants and a brute-force grid search --------------

ARENA = 3.0  # [m] half-width of the grid's square
H = 0.02  # [m] grid spacing
GRID = -ARENA + H * np.arange(round(2 * ARENA / H) + 1)


def layout(seed):
    """3-8 discs in the middle of the arena, start left and goal right, on
    grid nodes. Gaps between discs are 0 or at least 0.15 m (a narrower
    one is a passage the grid cannot resolve), and start and goal keep 0.1 m
    from every disc. Everything lies inside the arena, so the exact path does
    too (it stays in the convex hull of start, goal and discs)."""
    rng = np.random.default_rng(seed)
    while True:
        n = int(rng.integers(3, 9))
        centers = rng.uniform(-1.8, 1.8, (n, 2))
        radii = rng.uniform(0.25, 0.7, n)
        start = np.array([GRID[15], GRID[rng.integers(50, 251)]])
        goal = np.array([GRID[-16], GRID[rng.integers(50, 251)]])
        gap = np.hypot(*(centers[:, None] - centers[None]).transpose(2, 0, 1)) - radii[:, None] - radii[None]
        gap = gap[np.triu_indices(n, 1)]
        if np.any((gap > -0.05) & (gap < 0.15)):
            continue
        if any(np.min(np.hypot(*(centers - p).T) - radii) < 0.1 for p in (start, goal)):
            continue
        return start, goal, centers, radii


# 32 neighbours: every (dx, dy) with max(|dx|, |dy|) <= 3 and gcd 1, so the
# directions are at most 18.4 degrees apart and a straight run costs at most
# 1 / cos(9.2 deg) = 1.3 % more than its length.
OFFSETS = np.array([(dx, dy) for dx in range(-3, 4) for dy in range(-3, 4) if math.gcd(dx, dy) == 1])


def grid_length(start, goal, centers, radii):
    """Shortest path on the 32-connected grid over the arena; an edge counts
    only if its whole segment stays outside every open disc. inf if none.

    Dijkstra, vectorised: with every edge at least H long, all unsettled
    nodes below (least tentative distance + H) are final, so they settle and
    relax their edges together."""
    n = len(GRID)
    x, y = np.meshgrid(GRID, GRID, indexing="xy")  # node (iy, ix) at (GRID[ix], GRID[iy])
    ix, iy = np.meshgrid(np.arange(n), np.arange(n), indexing="xy")
    valid = np.empty((n * n, len(OFFSETS)), dtype=bool)
    for o, (dx, dy) in enumerate(OFFSETS):
        ok = (ix + dx >= 0) & (ix + dx < n) & (iy + dy >= 0) & (iy + dy < n)
        ex, ey = dx * H, dy * H
        t_den = ex * ex + ey * ey
        for (cx, cy), r in zip(centers, radii):
            t = np.clip(((cx - x) * ex + (cy - y) * ey) / t_den, 0.0, 1.0)
            ok &= np.square(x + t * ex - cx) + np.square(y + t * ey - cy) >= r * r
        valid[:, o] = ok.ravel()
    step = OFFSETS[:, 1] * n + OFFSETS[:, 0]
    weight = H * np.hypot(OFFSETS[:, 0], OFFSETS[:, 1])

    def node(p):
        return int(np.argmin(np.abs(GRID - p[1]))) * n + int(np.argmin(np.abs(GRID - p[0])))

    source, target = node(start), node(goal)
    dist = np.full(n * n, np.inf)
    dist[source] = 0.0
    settled = np.zeros(n * n, dtype=bool)
    while not settled[target]:
        open_dist = np.where(settled, np.inf, dist)
        least = open_dist.min()
        if not np.isfinite(least):
            return math.inf
        front = np.flatnonzero(open_dist < least + H)
        settled[front] = True
        ok = valid[front]
        np.minimum.at(dist, (front[:, None] + step)[ok], (dist[front][:, None] + weight)[ok])
    return float(dist[target])


SEEDS = range(20)


@pytest.mark.parametrize("seed", SEEDS)
def test_agrees_with_a_grid_search(seed):
    start, goal, centers, radii = layout(seed)
    path = shortest_path(start, goal, centers, radii)
    grid = grid_length(start, goal, centers, radii)
    if path is None:
        assert grid == math.inf
        return
    # The grid path is feasible, so it can never beat the exact one ...
    assert path.length <= grid + 1e-6
    # ... and it converges to it: 1.3 % for the directions, a few H for the
    # detours around the discs.
    assert grid <= path.length * 1.03 + 3 * H


@pytest.mark.parametrize("seed", SEEDS)
def test_the_waypoints_trace_a_collision_free_curve_of_the_stated_length(seed):
    start, goal, centers, radii = layout(seed)
    path = shortest_path(start, goal, centers, radii)
    assert path is not None
    np.testing.assert_array_equal(path.waypoints[[0, -1]], [start, goal])
    length, clearance = trace(path, centers, radii)
    assert length == pytest.approx(path.length, abs=1e-9)
    assert clearance >= -1e-9


def rotation(theta):
    return np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])


@pytest.mark.parametrize("seed", SEEDS)
def test_the_length_is_symmetric_and_invariant_under_rigid_motions(seed):
    start, goal, centers, radii = layout(seed)
    length = shortest_path(start, goal, centers, radii).length
    assert shortest_path(goal, start, centers, radii).length == pytest.approx(length, abs=1e-9)
    rng = np.random.default_rng(1000 + seed)
    turn, shift = rotation(rng.uniform(0, 2 * math.pi)), rng.uniform(-50, 50, 2)
    moved = shortest_path(turn @ start + shift, turn @ goal + shift, centers @ turn.T + shift, radii)
    assert moved.length == pytest.approx(length, abs=1e-9)
