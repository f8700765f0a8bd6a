"""Memory and time stay bounded on large scenes the schema accepts: the exact
optimal-path bound on 10000 static discs, and walls whose expansion into
discs would not fit (docs/reference.md, "Limits")."""

import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from research.config import ObstacleConfig, ScenarioConfig, WallConfig
from research.world.optimal_path import GraphTooLarge, shortest_path
from research.world.scenario import ScenarioError, build_scenario, wall_disc_count, wall_discs

ROOT = Path(__file__).resolve().parents[2]
ROBOT = 0.2  # [m] RobotConfig's default radius


def clutter(n: int, seed: int = 0, trip: float | None = None):
    """n static discs at random_clutter's density (12 discs on 10 m x 10 m,
    radii 0.2-0.6 m, overlaps allowed): a square of side 10 m * sqrt(n / 12),
    289 m for n = 10000. Start and goal at opposite corners, or, with
    ``trip`` [m], that far apart along the diagonal from the middle. Discs
    within 0.3 m of start or goal (inflated) are drawn again. Returns start,
    goal (2,), centres (n, 2), radii (n,), not inflated."""
    rng = np.random.default_rng(seed)
    side = 10.0 * math.sqrt(n / 12)
    if trip is None:
        start, goal = np.array([0.5, 0.5]), np.array([side - 0.5, side - 0.5])
    else:
        mid, step = np.full(2, side / 2), np.full(2, trip / (2 * math.sqrt(2)))
        start, goal = mid - step, mid + step
    centers = rng.uniform(0.0, side, (n, 2))
    radii = rng.uniform(0.2, 0.6, n)
    while True:
        bad = np.zeros(n, dtype=bool)
        for p in (start, goal):
            bad |= np.hypot(*(centers - p).T) < radii + ROBOT + 0.3
        if not bad.any():
            return start, goal, centers, radii
        centers[bad] = rng.uniform(0.0, side, (int(bad.sum()), 2))


def test_the_clutter_scene_is_deterministic_and_keeps_start_and_goal_clear():
    a, b = clutter(500, seed=3), clutter(500, seed=3)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    start, goal, centers, radii = a
    assert centers.shape == (500, 2) and radii.shape == (500,)
    for p in (start, goal):
        assert np.min(np.hypot(*(centers - p).T) - radii - ROBOT) >= 0.3


def around_the_end(a, half, radius):
    """From (-a, 0) to (a, 0) round the end disc (0, half) of a wall along
    x = 0: two tangents and the arc between them."""
    d = math.hypot(a, half)
    arc = 2 * math.pi - 2 * math.atan2(a, half) - 2 * math.acos(radius / d)
    return 2 * math.sqrt(d * d - radius * radius) + radius * arc


def test_a_long_straight_wall_keeps_its_exact_length_and_few_edges():
    # 601 discs: every bitangent along a side touches the discs in between
    # and is dropped as redundant; the budget of 20 edges a disc would fail
    # with the O(N^2) = 360000 of them.
    n, spacing, radius = 601, 0.05, 0.1
    half = (n - 1) * spacing / 2
    centers = np.stack([np.zeros(n), np.linspace(-half, half, n)], axis=1)
    path = shortest_path((-2.0, 0.0), (2.0, 0.0), centers, np.full(n, radius), max_edges=20 * n)
    assert path.length == pytest.approx(around_the_end(2.0, half, radius), abs=1e-9)


def scattered_around_an_enclosed_goal(n: int):
    """n - 24 discs of 5 cm over a 2 km square, nearly all in view of one
    another, and the goal at the centre of a closed ring of 24 overlapping
    discs: A* has to expand every disc to find that there is no path, over
    O(N^2) free segments."""
    rng = np.random.default_rng(0)
    angles = np.linspace(0.0, 2 * math.pi, 24, endpoint=False)
    ring = 1.5 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    centers = np.vstack([rng.uniform(-1000.0, 1000.0, (n - 24, 2)), ring])
    return (-1001.0, 0.0), (0.0, 0.0), centers, np.r_[np.full(n - 24, 0.05), np.full(24, 0.3)]


def test_a_graph_past_the_edge_budget_stops_with_the_limit_named():
    start, goal, centers, radii = scattered_around_an_enclosed_goal(150)
    assert shortest_path(start, goal, centers, radii) is None  # within the default budget: no path
    with pytest.raises(GraphTooLarge, match=r"more than 5000 tangent-graph edges .*sim\.path_bound_max_edges"):
        shortest_path(start, goal, centers, radii, max_edges=5000)


def test_the_run_passes_its_edge_budget_to_the_bound_and_says_why_it_has_none(tmp_path, caplog):
    """sim.path_bound_max_edges reaches the bound: u_trap's tangent graph
    has more than 10 edges, so the run has no bound, null ratios, and a
    warning naming the setting; with the default it has its exact bound."""
    import logging

    from research.run import run
    from tests.conftest import compose_run

    _, cfg = compose_run(["scenario=u_trap", "planner=iapf", "log.enabled=false", "sim.path_bound_max_edges=10"])
    with caplog.at_level(logging.WARNING):
        m = run(cfg, tmp_path / "small", "test")
    assert m["optimal_path_kind"] == "none" and m["path_length_ratio"] is None
    assert "sim.path_bound_max_edges" in caplog.text
    _, cfg = compose_run(["scenario=u_trap", "planner=iapf", "log.enabled=false"])
    assert run(cfg, tmp_path / "default", "test")["optimal_path_kind"] == "shortest_path"


def scenario_cfg(**kw) -> ScenarioConfig:
    cfg = ScenarioConfig(name="big", **kw)
    cfg.robot.start, cfg.goal.position = [0.0, -1.0], [0.0, 1.0]
    return cfg


@pytest.mark.parametrize("end, radius", [([1e6, 5.0], 0.1), ([10.0, 5.0], 1e-300), ([1e300, 5.0], 1e-300)])
def test_a_wall_too_long_to_expand_is_refused_at_once_naming_the_setting(end, radius):
    cfg = scenario_cfg(walls=[WallConfig(start=[0.0, 5.0], end=end, radius=radius)])
    t = time.perf_counter()
    with pytest.raises(ScenarioError, match=r"scenario\.walls\[0\] alone makes .* discs .* scenario\.max_discs = 10000"):
        build_scenario(cfg)
    assert time.perf_counter() - t < 0.1  # counted, not expanded


def test_the_disc_limit_counts_obstacles_and_wall_discs_and_can_be_raised():
    wall = WallConfig(start=[-10.0, 5.0], end=[10.0, 5.0], radius=0.1)  # 20 m / (0.5 * 0.1 m) + 1 = 401 discs
    assert wall_disc_count(wall, 0.5) == len(wall_discs(wall, 0.5)) == 401
    with pytest.raises(ScenarioError, match=r"with scenario\.walls\[1\] the scene has 802 discs .*max_discs = 801"):
        build_scenario(scenario_cfg(walls=[wall, wall], max_discs=801))
    assert build_scenario(scenario_cfg(walls=[wall, wall], max_discs=802)).n_obstacles == 802
    obstacles = [ObstacleConfig(center=[5.0 + i, 0.0], radius=0.1) for i in range(3)]
    with pytest.raises(ScenarioError, match=r"the scene has 805 discs .*max_discs = 802"):
        build_scenario(scenario_cfg(walls=[wall, wall], obstacles=obstacles, max_discs=802))
    with pytest.raises(ScenarioError, match=r"the scene has 3 obstacles, more than scenario\.max_discs = 2"):
        build_scenario(scenario_cfg(obstacles=obstacles, max_discs=2))
    assert build_scenario(scenario_cfg(obstacles=obstacles, max_discs=3)).n_obstacles == 3


# [bytes] the child's address-space limit: far above what the fixed code
# maps, far below the 24 GB that building all O(N^2) bitangents at once
# asked for (that ends in a MemoryError, and the child fails)
ADDRESS_SPACE = 6 << 30
PEAK_RSS = 2 << 30  # [bytes] the documented budget (docs/reference.md, "Limits")

CHILD = """
import sys, numpy as np
from research.config import ObstacleConfig, ScenarioConfig
from research.episode.metrics import path_bound
from research.world.scenario import build_scenario
data = np.load(sys.argv[1])
cfg = ScenarioConfig(name="clutter", obstacles=[ObstacleConfig(center=c.tolist(), radius=float(r))
                                                for c, r in zip(data["centers"], data["radii"])])
cfg.robot.start, cfg.goal.position = data["start"].tolist(), data["goal"].tolist()
bound = path_bound(build_scenario(cfg))
print(bound.kind, repr(bound.length), bound.reason)
"""


def bound_in_a_child(tmp_path: Path, start, goal, centers, radii):
    """``path_bound`` of the scene (as ``research.run`` computes it before the
    episode) in a child limited to ADDRESS_SPACE. The scene goes in as a
    dataclass, not as YAML: Hydra's composition of 10000 obstacles alone
    takes a minute. Returns (returncode, output, peak RSS [bytes], seconds)."""
    np.savez(tmp_path / "scene.npz", start=start, goal=goal, centers=centers, radii=radii)

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))

    t = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(tmp_path / "scene.npz")], cwd=ROOT,
                            preexec_fn=limit, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    _, status, usage = os.wait4(proc.pid, 0)  # this child's own rusage, whatever ran before
    out = proc.stdout.read()
    proc.stdout.close()
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, out, usage.ru_maxrss * 1024, time.perf_counter() - t  # ru_maxrss: kB on Linux


def test_the_bound_of_10000_static_discs_fits_in_2_gb(tmp_path):
    # a 20 m trip across the middle of the 289 m scene: A* expands few
    # circles, so this is quick; building every bitangent at once (the
    # O(N^2) graph) does not fit whatever the trip
    start, goal, centers, radii = clutter(10000, trip=20.0)
    code, out, peak, seconds = bound_in_a_child(tmp_path, start, goal, centers, radii)
    assert code == 0, out
    kind, length, *_ = out.split()
    assert kind == "shortest_path" and 19.0 < float(length) < 30.0, out
    assert peak < PEAK_RSS, f"peak RSS {peak / 2**20:.0f} MB"
    assert seconds < 60.0


@pytest.mark.skipif(os.environ.get("RESEARCH_LONG") != "1", reason="minutes: RESEARCH_LONG=1 runs it")
def test_the_bound_corner_to_corner_of_10000_static_discs_fits_in_2_gb(tmp_path):
    start, goal, centers, radii = clutter(10000)
    code, out, peak, seconds = bound_in_a_child(tmp_path, start, goal, centers, radii)
    assert code == 0, out
    assert out.split()[0] == "shortest_path", out
    assert peak < PEAK_RSS, f"peak RSS {peak / 2**20:.0f} MB"
    assert seconds < 600.0
