"""The two families drawn after the paper's layouts (research.world.families):
symmetric_trap (5.1) and passing_disc (5.2), over many seeds, with the
parameters of their conf/family files and with FamilyConfig's defaults.
(The invariants every family keeps are also tested, with the defaults, in
test_families.py.)"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from research.maths.potential_fields import iapf_forces
from research.world import families as fm
from research.world.families import FamilyConfig, free_path_exists, generate
from research.world.scenario import build_scenario
from tests.conftest import compose_run

SEEDS = range(100)


def family(name: str) -> FamilyConfig:
    """The family as experiment=paper_claims composes it (conf/family/NAME.yaml)."""
    return compose_run([f"family={name}"])[1].family


@pytest.fixture(scope="module", params=["yaml", "defaults"])
def drawn(request):
    """name -> (FamilyConfig, [(ScenarioConfig, Scenario)] over SEEDS)."""
    out = {}
    for name in ("symmetric_trap", "passing_disc"):
        fam = family(name) if request.param == "yaml" else FamilyConfig(name=name)
        cfgs = [generate(fam, seed) for seed in SEEDS]
        out[name] = fam, [(cfg, build_scenario(cfg)) for cfg in cfgs]
    return out


def frame(sc):
    """Start, the unit vector along the start-goal line, its normal, its length."""
    d = sc.goal - sc.start
    length = float(np.hypot(*d))
    e = d / length
    return sc.start, e, np.array([-e[1], e[0]]), length


def common_invariants(fam: FamilyConfig, cfg, sc) -> None:
    c, r = sc.obstacle_centers, sc.obstacle_radii
    for point in (sc.start, sc.goal):
        assert np.min(np.hypot(*(c - point).T) - r - sc.robot_radius) >= fam.clearance - 1e-12, cfg.name
    gaps = np.hypot(*(c[:, None] - c[None]).transpose(2, 0, 1)) - r[:, None] - r[None]
    assert np.all(gaps[~np.eye(len(r), dtype=bool)] >= 0.0), cfg.name  # no overlap at t = 0
    static = ~np.any(sc.obstacle_velocities != 0.0, axis=1)
    assert np.all(np.abs(c[static]) + r[static, None] <= fam.size / 2.0 + 1e-12), cfg.name
    assert free_path_exists(sc), cfg.name
    if fam.max_time is not None:
        assert cfg.max_time == fam.max_time


def test_the_yaml_files_give_the_hand_made_scales():
    trap, passing = family("symmetric_trap"), family("passing_disc")
    assert trap.radius_min <= 0.6 <= trap.radius_max  # two_static's discs
    assert passing.radius_max == pytest.approx(0.6)  # static_and_moving's static discs, its moving one 0.8
    assert passing.radius_max * fm.PASSING_RADIUS[1] == pytest.approx(0.8)
    assert passing.speed_min <= 0.3 <= passing.speed_max
    assert trap.max_time == passing.max_time == 150.0


# --------------------------------------------------------------------------
# symmetric_trap
# --------------------------------------------------------------------------


def test_symmetric_trap_discs_are_mirror_images_about_the_line_and_block_it(drawn):
    fam, layouts = drawn["symmetric_trap"]
    radii, gaps, spans = [], [], []
    for cfg, sc in layouts:
        common_invariants(fam, cfg, sc)
        assert sc.n_obstacles == 2 and sc.is_static and not sc.from_wall.any(), cfg.name
        s, e, n, length = frame(sc)
        (c1, c2), (r1, r2) = sc.obstacle_centers, sc.obstacle_radii
        # the mirror of c1 about the start-goal line is c2
        rel = c1 - s
        mirror = s + (rel @ e) * e - (rel @ n) * n
        np.testing.assert_allclose(mirror, c2, rtol=0, atol=1e-9, err_msg=cfg.name)
        assert r1 == r2 and fam.radius_min <= r1 <= fam.radius_max
        # the pair's midpoint on the line, in front of the goal
        along = float((0.5 * (c1 + c2) - s) @ e) / length
        assert fm.SYMMETRIC_SPAN[0] - 1e-9 <= along <= fm.SYMMETRIC_SPAN[1] + 1e-9, cfg.name
        # narrower than the robot: the straight line is blocked
        gap = float(np.hypot(*(c1 - c2))) - r1 - r2
        assert 0.0 <= gap < 2.0 * sc.robot_radius, cfg.name
        assert fm.segment_point_distance(sc.start, sc.goal, sc.obstacle_centers).max() < r1 + sc.robot_radius
        radii.append(r1), gaps.append(gap), spans.append(along)
    # the draws cover their ranges, not one corner of them
    for values, (lo, hi) in ((radii, (fam.radius_min, fam.radius_max)),
                             (gaps, tuple(2.0 * fam.robot_radius * np.array(fm.SYMMETRIC_GAP))),
                             (spans, fm.SYMMETRIC_SPAN)):
        assert min(values) < lo + 0.2 * (hi - lo) and max(values) > hi - 0.2 * (hi - lo)


def test_symmetric_trap_forces_balance_on_the_symmetry_line(drawn):
    """On the line the lateral forces cancel (to rounding), and the force
    along it changes sign between the start and the pair: an equilibrium of
    the Improved APF in front of the discs, the paper's local minimum."""
    _, layouts = drawn["symmetric_trap"]
    gains = compose_run(["planner=iapf"])[1].gains
    for cfg, sc in layouts[:30]:
        s, e, n, length = frame(sc)
        c = sc.obstacle_centers
        in_front = float((c.mean(axis=0) - s) @ e) - sc.obstacle_radii[0] - sc.robot_radius
        points = s + np.linspace(0.0, in_front - 1e-3, 200)[:, None] * e
        att, rep = iapf_forces(points, sc.goal, c, sc.obstacle_radii, sc.robot_radius, gains)
        total = att + rep
        assert np.abs(total @ n).max() <= 1e-9, cfg.name
        along = total @ e
        assert along[0] > 0.0 > along[-1], cfg.name


def test_iapf_is_stuck_and_both_hybrids_reach_on_a_drawn_trap():
    """The family does what 5.1's layout does, on a layout drawn with an
    arbitrary rotation (rounding breaks the symmetry by 1e-16 m only)."""
    from research.episode.simulate import simulate
    from research.planners import build_planner

    outcomes = {}
    for planner in ("iapf", "iapf_mvvo"):
        _, cfg = compose_run([f"planner={planner}", "family=symmetric_trap", "seed=3"])
        sc = build_scenario(generate(cfg.family, cfg.seed))
        ep = simulate(sc, build_planner(cfg.planner, cfg.gains), cfg.sim, np.random.default_rng(3), seed=3)
        outcomes[planner] = ep.outcome
    assert outcomes == {"iapf": "stuck", "iapf_mvvo": "reached"}


# --------------------------------------------------------------------------
# passing_disc
# --------------------------------------------------------------------------


def test_passing_disc_static_discs_flank_the_line_and_the_moving_one_crosses_it_in_time(drawn):
    fam, layouts = drawn["passing_disc"]
    delays = []
    for cfg, sc in layouts:
        common_invariants(fam, cfg, sc)
        s, e, n, length = frame(sc)
        moving = np.any(sc.obstacle_velocities != 0.0, axis=1)
        assert sc.n_obstacles == 3 and moving.sum() == 1, cfg.name
        # two static discs, one either side, clear of the robot on the line
        c, r = sc.obstacle_centers[~moving], sc.obstacle_radii[~moving]
        lateral = (c - s) @ n
        assert lateral[0] * lateral[1] < 0.0, cfg.name
        free = np.abs(lateral) - r - sc.robot_radius
        assert np.all((free >= fm.PASSING_LATERAL[0] - 1e-9) & (free <= fm.PASSING_LATERAL[1] + 1e-9)), cfg.name
        along = (c - s) @ e / length
        assert np.all((along >= fm.PASSING_STATIC_SPAN[0] - 1e-9) & (along <= fm.PASSING_STATIC_SPAN[1] + 1e-9))
        assert np.all((r >= fam.radius_min) & (r <= fam.radius_max))
        # the moving disc: larger, at the family's speeds, about perpendicular to the line
        (c0,), (u,), (rm,) = sc.obstacle_centers[moving], sc.obstacle_velocities[moving], sc.obstacle_radii[moving]
        assert fm.PASSING_RADIUS[0] * fam.radius_max - 1e-12 <= rm <= fm.PASSING_RADIUS[1] * fam.radius_max + 1e-12
        speed = float(np.hypot(*u))
        assert fam.speed_min <= speed <= fam.speed_max
        assert abs(u @ n) / speed >= math.cos(fm.PASSING_MAX_ANGLE) - 1e-12
        # its centre crosses the line at t_cross, within the segment's span,
        # within PASSING_DELAY of the robot's arrival there at max_speed
        t_cross = -((c0 - s) @ n) / (u @ n)
        where = float((c0 + u * t_cross - s) @ e)
        assert fm.PASSING_SPAN[0] * length - 1e-9 <= where <= fm.PASSING_SPAN[1] * length + 1e-9, cfg.name
        delay = t_cross - fm.arrival_time(where, sc.max_speed, sc.max_accel)
        assert fm.PASSING_DELAY[0] - 1e-9 <= delay <= fm.PASSING_DELAY[1] + 1e-9, cfg.name
        assert 0.0 < t_cross < sc.max_time
        delays.append(delay)
    # both sides of the window occur: before and after the robot's arrival
    assert min(delays) < 0.0 < max(delays)


# --------------------------------------------------------------------------
# both: seeded from the seed only
# --------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["symmetric_trap", "passing_disc"])
def test_claim_families_are_reproducible_from_the_seed_alone(name):
    fam = family(name)
    first = [generate(fam, seed) for seed in range(20)]
    np.random.seed(12345)
    random.seed(12345)
    state = np.random.get_state()
    again = [generate(fam, seed) for seed in range(20)]
    assert again == first
    after = np.random.get_state()  # the global generator is neither used nor moved
    assert state[0] == after[0] and np.array_equal(state[1], after[1]) and state[2:] == after[2:]
    layouts = {tuple(tuple(ob.center) for ob in cfg.obstacles) for cfg in first}
    assert len(layouts) == len(first)  # every seed its own layout
    assert len({(tuple(c.robot.start), tuple(c.goal.position)) for c in first}) == len(first)
