"""The compiled MV decision (research.maths.velocity_obstacles) against the numpy
reference (research.maths.vo_numpy, section 2.3.2, Eq. 1-4).

Compared, case by case: the fallback kind, the velocity and the half-angle
of the wedge it came from, on the seeded timing scenes of
research.bench.scenes (N = 0 to 1000, static and moving) with the default
VOConfig, and on a few hundred small random scenes that reach every branch:
finite and infinite horizons, accept_stop on and off, wedges from a ray to
the whole RV, a robot at rest, slow, at max speed or too fast to stay in RV,
a robot touching or inside an inflated disc, at its goal, in a crowd that
leaves RAV empty and in the open. Every compiled choice that claims to be
safe ("none", "widened") is also checked against the reference's exact
membership test, RV and the wedge. The two whole-union helpers
(time_to_collision, in_union) are compared on random velocities.

Tolerances: the fallback kind, the half-angle used and membership are
decisions and must be identical. Velocities (about 0.5 m/s) may differ by
rounding only: the compiled trig comes from LLVM's libm, not numpy's, so
they are compared to 1e-12 m/s (about 1e4 ulps), far below any physical
difference and far below the 1e-10 nudges of the exact candidates, so a
different vertex would show. Times to collision are compared to rtol 1e-12.
RV and wedge membership allow the reference's own rounding slack (1e-9
relative, 1e-12 absolute). Near-ties (speeds within SPEED_TIE_TOLERANCE and
angles equal up to rounding) are held to the same 1e-12: the compiled module
promises the reference's choice, so a tie it breaks differently is reported,
not hidden.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import pytest

pytest.importorskip("numba")

from research.bench import scenes as ps  # noqa: E402
from research.maths import vo_numpy as vo  # noqa: E402
from research import vo_compiled  # noqa: E402
from research.config import VOConfig  # noqa: E402

VELOCITY_ATOL = 1e-12  # [m/s] rounding of a different libm, see the docstring
TTC_RTOL = 1e-12  # [-]
RV_RTOL, RV_ATOL = 1e-9, 1e-12  # [-], [m/s]
WEDGE_ATOL = 1e-9  # [rad]
FALLBACKS = ("none", "widened", "max_ttc", "stop")

HORIZONS = (0.5, 2.0, 5.0, math.inf)  # [s]
HALF_ANGLES = (0.0, 0.3, math.pi / 3, math.pi / 2, math.pi)  # [rad]
SPEED_KINDS = ("rest", "slow", "at_max", "over_max", "too_fast")
SCENE_KINDS = ("open", "blocked", "touching", "crowd", "clutter")
N_RANDOM = 250


# --------------------------------------------------------------------------
# Cases
# --------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Case:
    """Every input of one MV decision, as the compiled call takes them."""

    name: str
    position: np.ndarray  # (2,) [m]
    goal: np.ndarray  # (2,) [m]
    v_current: np.ndarray  # (2,) [m/s]
    max_speed: float  # [m/s]
    max_accel: float  # [m/s^2]
    dt: float  # [s]
    robot_radius: float  # [m]
    centers: np.ndarray  # (N, 2) [m]
    radii: np.ndarray  # (N,) [m]
    velocities: np.ndarray  # (N, 2) [m/s]
    horizon: float  # [s]
    margin: float  # [m]
    half_angle: float  # [rad]
    widen_step: float  # [rad]
    accept_stop: bool
    n_headings: int
    n_speeds: int
    tags: tuple[str, ...] = field(default=())

    def describe(self) -> str:
        """All inputs at full precision, to paste into a reproduction."""
        return (
            f"{self.name} {self.tags}: position={self.position.tolist()}, goal={self.goal.tolist()}, "
            f"v_current={self.v_current.tolist()}, max_speed={self.max_speed!r}, max_accel={self.max_accel!r}, "
            f"dt={self.dt!r}, robot_radius={self.robot_radius!r}, centers={self.centers.tolist()}, "
            f"radii={self.radii.tolist()}, velocities={self.velocities.tolist()}, horizon={self.horizon!r}, "
            f"margin={self.margin!r}, half_angle={self.half_angle!r}, widen_step={self.widen_step!r}, "
            f"accept_stop={self.accept_stop!r}, n_headings={self.n_headings}, n_speeds={self.n_speeds}"
        )


def perf_case(n: int, moving: bool, seed: int) -> Case:
    obs, _ = ps.scene(n, moving=moving, seed=seed)
    cfg = VOConfig()
    return Case(
        f"perf(n={n}, moving={moving}, seed={seed})", obs.position, obs.goal, obs.velocity, obs.max_speed,
        obs.max_accel, obs.dt, obs.radius, obs.obstacle_centers, obs.obstacle_radii, obs.obstacle_velocities,
        cfg.horizon, cfg.margin, cfg.half_angle, cfg.widen_step, cfg.accept_stop, cfg.n_headings, cfg.n_speeds,
    )


def unit_at(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


def units_at(angles: np.ndarray) -> np.ndarray:
    """(n, 2) unit vectors at the (n,) angles [rad]."""
    return np.column_stack([np.cos(angles), np.sin(angles)])


def current_velocity(kind: str, max_speed: float, reach: float, heading: float, rng: np.random.Generator) -> np.ndarray:
    """v_current of one of SPEED_KINDS [m/s]. "over_max": faster than
    max_speed but RV is still a lens; "too_fast": |v| > max_speed + reach, RV
    is empty."""
    speed = {
        "rest": 0.0,
        "slow": 0.3 * max_speed,
        "at_max": max_speed,
        "over_max": max_speed + 0.5 * reach,
        "too_fast": (max_speed + reach) * rng.uniform(1.05, 2.0),
    }[kind]
    return speed * unit_at(heading)


def random_obstacles(kind: str, p: np.ndarray, ghat: np.ndarray, inflate: float, rng: np.random.Generator):
    """(centers (N, 2), radii (N,), velocities (N, 2)) of one of SCENE_KINDS
    around the robot at p, ``inflate`` = robot radius + margin [m]."""
    moving = bool(rng.random() < 0.5)

    def speeds(n: int, top: float = 0.4) -> np.ndarray:
        if not moving:
            return np.zeros((n, 2))
        return top * np.sqrt(rng.random(n))[:, None] * units_at(rng.uniform(-np.pi, np.pi, n))

    def around(n: int, lo: float, hi: float) -> np.ndarray:
        dist = rng.uniform(lo, hi, n)
        return p + dist[:, None] * units_at(rng.uniform(-np.pi, np.pi, n))

    if kind == "open":  # few discs, far: the wedge is usually free
        n = int(rng.integers(0, 4))
        return around(n, 2.5, 6.0), rng.uniform(0.1, 0.4, n), speeds(n)
    if kind == "blocked":  # a wide disc across the goal line, a few others
        n = int(rng.integers(0, 3))
        c = np.concatenate([(p + rng.uniform(0.9, 1.6) * ghat)[None], around(n, 1.0, 3.0)])
        r = np.concatenate([[rng.uniform(0.4, 0.8)], rng.uniform(0.1, 0.4, n)])
        return c, r, np.concatenate([np.zeros((1, 2)) if rng.random() < 0.6 else speeds(1), speeds(n)])
    if kind == "touching":  # robot on the boundary of, inside, or at the centre of an inflated disc
        r0 = float(rng.uniform(0.1, 0.5))
        mode = rng.choice(["touch", "inside", "centre"])
        inflated = r0 + inflate  # the same sum as both implementations form
        depth = {"touch": inflated, "inside": rng.uniform(0.2, 0.9) * inflated, "centre": 0.0}[mode]
        # Axis-aligned, so |c - p| == R exactly when touching.
        axis = [np.array([1.0, 0.0]), np.array([0.0, -1.0]), np.array([-1.0, 0.0])][int(rng.integers(0, 3))]
        c0 = p + depth * axis
        n = int(rng.integers(0, 4))
        c = np.concatenate([c0[None], around(n, 0.8, 3.0)])
        return c, np.concatenate([[r0], rng.uniform(0.1, 0.4, n)]), speeds(n + 1)
    if kind == "crowd":  # a ring closing in on the robot: often no RAV at all
        n = int(rng.integers(6, 14))
        angles = np.linspace(-np.pi, np.pi, n, endpoint=False) + rng.uniform(-0.1, 0.1, n)
        dirs = units_at(angles)
        dist = rng.uniform(0.7, 1.2, n)
        c = p + dist[:, None] * dirs
        u = -rng.uniform(0.3, 0.8, n)[:, None] * dirs if rng.random() < 0.8 else np.zeros((n, 2))
        return c, rng.uniform(0.25, 0.45, n), u
    # "clutter": a handful of discs at all distances, some may overlap the robot
    n = int(rng.integers(3, 16))
    return around(n, 0.3, 3.0), rng.uniform(0.05, 0.5, n), speeds(n)


def random_case(i: int, rng: np.random.Generator) -> Case:
    kind = SCENE_KINDS[i % len(SCENE_KINDS)]
    position = rng.uniform(-2.0, 2.0, 2)
    at_goal = bool(rng.random() < 0.1)
    goal_heading = float(rng.uniform(-np.pi, np.pi))
    goal = position.copy() if at_goal else position + rng.uniform(1.0, 6.0) * unit_at(goal_heading)
    max_speed = float(rng.uniform(0.3, 1.0))
    max_accel = float(rng.uniform(0.5, 3.0))
    dt = float(rng.choice([0.05, 0.1, 0.2]))
    speed_kind = SPEED_KINDS[int(rng.integers(0, len(SPEED_KINDS)))]
    v_current = current_velocity(
        speed_kind, max_speed, max_accel * dt, goal_heading + rng.uniform(-1.5, 1.5), rng
    )
    robot_radius = float(rng.uniform(0.1, 0.3))
    margin = float(rng.choice([0.0, 0.02, 0.05]))
    centers, radii, velocities = random_obstacles(kind, position, unit_at(goal_heading), robot_radius + margin, rng)
    return Case(
        f"random[{i}]", position, goal, v_current, max_speed, max_accel, dt, robot_radius,
        centers.reshape(-1, 2), radii.reshape(-1), velocities.reshape(-1, 2),
        float(HORIZONS[int(rng.integers(0, len(HORIZONS)))]), margin,
        float(HALF_ANGLES[int(rng.integers(0, len(HALF_ANGLES)))]), float(rng.choice([np.pi / 12, 0.4])),
        bool(rng.random() < 0.5), int(rng.choice([12, 72])), int(rng.choice([3, 6])),
        tags=(kind, speed_kind) + (("at_goal",) if at_goal else ()),
    )


def random_cases() -> list[Case]:
    rng = np.random.default_rng(20240611)
    return [random_case(i, rng) for i in range(N_RANDOM)]


PERF_CASES = [perf_case(n, m, s) for n in (0, 2, 10, 100, 1000) for m in (False, True) for s in (0, 1, 2)]
RANDOM_CASES = random_cases()

# Found by the same generator with other seeds (1 and 2, 1000 cases each):
# a wide static disc centred on the goal line in front of a robot at rest, so
# the two tangent velocities on either side have the same speed and the same
# angle to the goal up to rounding. Kept because the compiled path is meant to
# return the reference's choice, and here it does not.
TIE_CASES = [
    Case(
        "mirror tie, moving, horizon 2 (seed 1, case 466)",
        np.array([-0.3388385999018615, 0.68461028502669]),
        np.array([-1.0456503544226867, 2.1162412958836128]),
        np.array([-0.0, 0.0]),
        0.48458936890043947, 2.7561299256683407, 0.1, 0.20080294267975307,
        np.array([
            [-0.7511858259412596, 1.5198101416547654],
            [-2.20703221302017, -1.1693257715224967],
            [-1.48643815488419, 0.5442629946092149],
        ]),
        np.array([0.48233321253976447, 0.1615226895000576, 0.3948396300896456]),
        np.array([[0.0, 0.0], [0.287110246900129, -0.13364368208902785], [-0.03795671199416342, 0.22104566420409194]]),
        2.0, 0.05, 3.141592653589793, 0.2617993877991494, False, 72, 6,
    ),
    Case(
        "mirror tie, static, widened (seed 2, case 191)",
        np.array([-0.002126697131823896, -1.4578874428526283]),
        np.array([0.3383951748245008, 1.7174809409407734]),
        np.array([-0.0, 0.0]),
        0.42041547735485857, 1.8563465170999605, 0.1, 0.11004704230903924,
        np.array([
            [0.11782789416014125, -0.33931019995464595],
            [2.9085550911387528, -1.6281285000703083],
            [2.0475461268652433, -2.133077919785828],
        ]),
        np.array([0.5284349070870936, 0.3954404892059913, 0.3228514284125444]),
        np.zeros((3, 2)),
        math.inf, 0.0, 0.0, 0.4, False, 72, 3,
    ),
]



# --------------------------------------------------------------------------
# The two implementations on one case
# --------------------------------------------------------------------------


def cones_of(case: Case) -> vo.Cones:
    return vo.velocity_obstacles(
        case.position, case.robot_radius, case.centers, case.radii, case.velocities,
        horizon=case.horizon, margin=case.margin,
    )


def reference_choice(case: Case, strategy: str = "mv") -> tuple[np.ndarray, str, float]:
    args = (case.position, case.goal, case.v_current, case.max_speed, case.max_accel, case.dt, cones_of(case))
    if strategy == "tg":
        c = vo.to_goal(*args, n_headings=case.n_headings, n_speeds=case.n_speeds)
    else:
        c = vo.max_velocity(
            *args, half_angle=case.half_angle, widen_step=case.widen_step, accept_stop=case.accept_stop,
            n_headings=case.n_headings, n_speeds=case.n_speeds,
        )
    return c.velocity, c.fallback, float(c.half_angle_used)


def compiled_choice(case: Case, strategy: str = "mv") -> tuple[np.ndarray, str, float]:
    args = (case.position, case.goal, case.v_current, case.max_speed, case.max_accel, case.dt, case.robot_radius,
            case.centers, case.radii, case.velocities)
    common = dict(horizon=case.horizon, margin=case.margin, n_headings=case.n_headings, n_speeds=case.n_speeds)
    if strategy == "tg":
        return vo_compiled.to_goal(*args, **common)
    return vo_compiled.max_velocity(
        *args, half_angle=case.half_angle, widen_step=case.widen_step, accept_stop=case.accept_stop, **common
    )


def disagreement(case: Case, strategy: str = "mv") -> str | None:
    """None if both implementations make the same choice, else a report."""
    ref, got = reference_choice(case, strategy), compiled_choice(case, strategy)
    same = (
        ref[1] == got[1]
        and ref[2] == got[2]
        and np.allclose(got[0], ref[0], rtol=0.0, atol=VELOCITY_ATOL)
    )
    if same:
        return None
    return (
        f"{case.describe()} ({strategy})\n  reference: velocity={ref[0].tolist()}, fallback={ref[1]!r}, half_angle_used={ref[2]!r}"
        f"\n  compiled:  velocity={got[0].tolist()}, fallback={got[1]!r}, half_angle_used={got[2]!r}"
        f"\n  |dv| = {float(np.hypot(*(got[0] - ref[0]))):.3e} m/s"
    )


def angle_between(v: np.ndarray, direction: np.ndarray) -> float:
    """[rad] in [0, pi] from the unit ``direction`` to v; 0 for v = 0 (the
    stop belongs to every wedge)."""
    if v[0] == 0.0 and v[1] == 0.0:
        return 0.0
    return math.atan2(abs(direction[0] * v[1] - direction[1] * v[0]), float(v @ direction))


def safety_violations(case: Case, velocity: np.ndarray, fallback: str, half_angle_used: float) -> list[str]:
    """What is wrong with a choice that claims to be in RAV and in its wedge."""
    if fallback not in ("none", "widened"):
        return []
    out = []
    if vo.in_union(velocity[None], cones_of(case))[0]:
        out.append("in the union of the VOs (Eq. 3)")
    speed = float(np.hypot(*velocity))
    if speed > case.max_speed * (1.0 + RV_RTOL):
        out.append(f"|v| = {speed!r} > max_speed = {case.max_speed!r}")
    step = float(np.hypot(*(velocity - case.v_current)))
    reach = case.max_accel * case.dt
    if step > reach * (1.0 + RV_RTOL) + RV_ATOL:
        out.append(f"|v - v_current| = {step!r} > max_accel dt = {reach!r}")
    to_goal = case.goal - case.position
    if np.any(to_goal != 0.0):
        angle = angle_between(velocity, to_goal / np.hypot(*to_goal))
        if angle > half_angle_used + WEDGE_ATOL:
            out.append(f"angle to the goal {angle!r} > half_angle_used {half_angle_used!r}")
    return out


# --------------------------------------------------------------------------
# 1-3: the MV decision
# --------------------------------------------------------------------------


@pytest.mark.parametrize("case", PERF_CASES, ids=lambda c: c.name)
def test_perf_scene_choice_equals_reference(case):
    report = disagreement(case)
    assert report is None, report


@pytest.mark.parametrize("case", PERF_CASES, ids=lambda c: c.name)
def test_perf_scene_choice_is_safe_reachable_and_in_its_wedge(case):
    velocity, fallback, used = compiled_choice(case)
    assert safety_violations(case, velocity, fallback, used) == []


def test_random_scene_choices_equal_reference():
    reports = [r for r in map(disagreement, RANDOM_CASES) if r is not None]
    assert not reports, f"{len(reports)} of {len(RANDOM_CASES)} cases disagree:\n" + "\n".join(reports)


@pytest.mark.parametrize("case", TIE_CASES, ids=lambda c: c.name)
def test_symmetric_tie_choice_equals_reference(case):
    report = disagreement(case)
    assert report is None, report
    velocity, fallback, used = compiled_choice(case)
    assert safety_violations(case, velocity, fallback, used) == []


def test_random_scene_choices_are_safe_reachable_and_in_their_wedge():
    reports = []
    for case in RANDOM_CASES:
        velocity, fallback, used = compiled_choice(case)
        bad = safety_violations(case, velocity, fallback, used)
        if bad:
            reports.append(f"{case.describe()}\n  compiled {velocity.tolist()} ({fallback}, {used!r}): {bad}")
    assert not reports, "\n".join(reports)


def test_random_scenes_reach_every_fallback_and_parameter():
    """The agreement above means little for a branch no case reaches."""
    seen = {compiled_choice(case)[1] for case in RANDOM_CASES}
    assert seen == set(FALLBACKS)
    assert {case.horizon for case in RANDOM_CASES} == set(HORIZONS)
    assert {case.half_angle for case in RANDOM_CASES} == set(HALF_ANGLES)
    assert {case.accept_stop for case in RANDOM_CASES} == {False, True}
    tags = {t for case in RANDOM_CASES for t in case.tags}
    assert set(SPEED_KINDS) | set(SCENE_KINDS) | {"at_goal"} <= tags
    assert any(np.any(case.velocities != 0.0) for case in RANDOM_CASES)
    assert any(case.centers.shape[0] and np.all(case.velocities == 0.0) for case in RANDOM_CASES)
    touching = [c for c in RANDOM_CASES if "touching" in c.tags]
    assert any(cones_of(c).distance[0] == cones_of(c).radius[0] for c in touching)  # exactly on the boundary
    assert any(0.0 < cones_of(c).distance[0] < cones_of(c).radius[0] for c in touching)
    assert any(cones_of(c).distance[0] == 0.0 for c in touching)


def test_hand_built_crowd_leaves_no_rav_and_open_scene_is_free():
    """Eight discs closing in on a robot at rest: every reachable velocity is
    in some VO, so both implementations fall back to max_ttc. Without
    obstacles MV takes the full step towards the goal."""
    dirs = units_at(np.linspace(0.0, 2 * np.pi, 8, endpoint=False))
    crowd = Case(
        "crowd", np.zeros(2), np.array([4.0, 0.0]), np.zeros(2), 0.5, 1.0, 0.05, 0.2,
        1.0 * dirs, np.full(8, 0.35), -0.5 * dirs, math.inf, 0.02, math.pi / 3, math.pi / 12, False, 72, 6,
    )
    assert compiled_choice(crowd)[1] == "max_ttc"
    assert disagreement(crowd) is None
    empty = Case(
        "open", np.zeros(2), np.array([4.0, 0.0]), np.zeros(2), 0.5, 1.0, 0.05, 0.2,
        np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)), math.inf, 0.02, math.pi / 3, math.pi / 12, False, 72, 6,
    )
    velocity, fallback, used = compiled_choice(empty)
    assert fallback == "none" and used == math.pi / 3
    np.testing.assert_allclose(velocity, [0.05, 0.0], rtol=0.0, atol=VELOCITY_ATOL)  # |dv| = max_accel dt
    assert disagreement(empty) is None


# --------------------------------------------------------------------------
# 3b: the TG decision (half_angle, widen_step and accept_stop are MV's only)
# --------------------------------------------------------------------------


@pytest.mark.parametrize("case", PERF_CASES, ids=lambda c: c.name)
def test_perf_scene_tg_choice_equals_reference(case):
    report = disagreement(case, "tg")
    assert report is None, report


def test_random_and_tie_scene_tg_choices_equal_reference():
    cases = RANDOM_CASES + TIE_CASES
    reports = [r for r in (disagreement(c, "tg") for c in cases) if r is not None]
    assert not reports, f"{len(reports)} of {len(cases)} cases disagree:\n" + "\n".join(reports)


def test_tg_choices_on_the_goal_ray_are_safe_and_reachable():
    """A TG answer without a fallback is on the ray to the goal (its
    half-angle is 0), in RV and outside the union; the fallbacks are all
    reached, the ray's answer often."""
    reports, seen = [], []
    for case in PERF_CASES + RANDOM_CASES:
        velocity, fallback, used = compiled_choice(case, "tg")
        seen.append(fallback)
        assert used == (0.0 if fallback == "none" else math.pi)
        bad = safety_violations(case, velocity, fallback, used)
        if bad:
            reports.append(f"{case.describe()}\n  compiled TG {velocity.tolist()} ({fallback}): {bad}")
    assert not reports, "\n".join(reports)
    assert set(seen) == {"none", "max_ttc", "stop"} and seen.count("none") > 50


def test_tg_takes_the_full_step_to_the_goal_in_the_open_and_max_ttc_in_a_crowd():
    dirs = units_at(np.linspace(0.0, 2 * np.pi, 8, endpoint=False))
    crowd = Case(
        "crowd", np.zeros(2), np.array([4.0, 0.0]), np.zeros(2), 0.5, 1.0, 0.05, 0.2,
        1.0 * dirs, np.full(8, 0.35), -0.5 * dirs, math.inf, 0.02, math.pi / 3, math.pi / 12, False, 72, 6,
    )
    assert compiled_choice(crowd, "tg")[1] == "max_ttc" and disagreement(crowd, "tg") is None
    ahead = Case(  # a disc on the goal line: the ray is blocked beyond a speed, TG slows down on it
        "ahead", np.zeros(2), np.array([4.0, 0.0]), np.array([0.2, 0.0]), 0.5, 1.0, 0.05, 0.2,
        np.array([[1.0, 0.0]]), np.array([0.3]), np.zeros((1, 2)), 2.0, 0.02, math.pi / 3, math.pi / 12, False, 72, 6,
    )
    velocity, fallback, used = compiled_choice(ahead, "tg")
    # RV cuts the ray at s in [0.15, 0.25] m/s; with a 2 s horizon the disc's VO
    # on it starts at s = (1 - 0.3 - 0.2 - 0.02) / 2 = 0.24 m/s, its open boundary
    assert fallback == "none" and used == 0.0 and velocity[1] == 0.0
    np.testing.assert_allclose(velocity[0], (1.0 - 0.3 - 0.2 - 0.02) / 2.0, rtol=0.0, atol=1e-9)
    assert disagreement(ahead, "tg") is None


# --------------------------------------------------------------------------
# 4: the whole-union helpers
# --------------------------------------------------------------------------


def helper_scenes():
    """(case, velocities (K, 2)) over the random cases: velocities across RV
    and beyond, the stop, and each obstacle's own velocity (zero relative
    velocity, which never collides)."""
    rng = np.random.default_rng(7)
    for case in RANDOM_CASES[::2]:
        v = rng.uniform(-1.5, 1.5, (12, 2))
        yield case, np.concatenate([v, np.zeros((1, 2)), case.velocities[:3]])


def test_time_to_collision_and_in_union_equal_reference():
    reports, n_finite, n_inside = [], 0, 0
    for case, velocities in helper_scenes():
        cones = cones_of(case)
        ref_t = vo.time_to_collision(velocities, cones)
        ref_in = vo.in_union(velocities, cones)
        for v, rt, ri in zip(velocities, ref_t, ref_in):
            t = vo_compiled.time_to_collision(
                v, case.position, case.robot_radius, case.centers, case.radii, case.velocities, case.margin
            )
            inside = vo_compiled.in_union(
                v, case.position, case.robot_radius, case.centers, case.radii, case.velocities, case.margin,
                case.horizon,
            )
            same_t = (math.isinf(rt) and math.isinf(t) and (rt > 0) == (t > 0)) or (
                math.isfinite(t) and math.isclose(t, rt, rel_tol=TTC_RTOL, abs_tol=0.0)
            )
            if not same_t or inside != bool(ri):
                reports.append(
                    f"{case.describe()}\n  v={v.tolist()}: reference ttc={rt!r} in_union={bool(ri)}, "
                    f"compiled ttc={t!r} in_union={inside}"
                )
            n_finite += math.isfinite(rt)
            n_inside += bool(ri)
    assert not reports, "\n".join(reports)
    assert n_finite > 50 and n_inside > 50  # both answers are exercised


# --------------------------------------------------------------------------
# 5: bad input
# --------------------------------------------------------------------------


def bad_input_call(**changes):
    case = perf_case(2, moving=False, seed=0)
    kwargs = dict(
        horizon=case.horizon, margin=case.margin, half_angle=case.half_angle, widen_step=case.widen_step,
        accept_stop=case.accept_stop, n_headings=case.n_headings, n_speeds=case.n_speeds,
    )
    arrays = dict(centers=case.centers, radii=case.radii, velocities=case.velocities)
    for key in list(changes):
        if key in arrays:
            arrays[key] = changes.pop(key)
    kwargs.update(changes)
    return vo_compiled.max_velocity(
        case.position, case.goal, case.v_current, case.max_speed, case.max_accel, case.dt, case.robot_radius,
        arrays["centers"], arrays["radii"], arrays["velocities"], **kwargs,
    )


@pytest.mark.parametrize(
    "changes",
    [
        {"widen_step": 0.0},
        {"n_speeds": 0},
        {"centers": np.zeros((3, 2))},
        {"radii": np.full(3, 0.2)},
    ],
    ids=["widen_step=0", "n_speeds=0", "centers(3,2) vs radii(2,)", "radii(3,) vs centers(2,2)"],
)
def test_bad_input_raises(changes):
    assert bad_input_call() is not None  # the unchanged call is valid
    with pytest.raises(ValueError):
        bad_input_call(**changes)


# --------------------------------------------------------------------------
# IAPF-MVVO's compiled field (research.maths.fields_kernel) against the numpy one
# --------------------------------------------------------------------------


def _field_cases():
    from research.config import GainsConfig
    from research.bench.scenes import scene

    rng = np.random.default_rng(7)
    cases = []
    for n, moving in ((0, False), (2, False), (100, True), (1000, False)):
        obs, _ = scene(n, moving, seed=3)
        cases.append((f"perf scene n={n}", obs, GainsConfig()))
    base, _ = scene(40, False, seed=5)
    # walls: runs of discs sharing a group id, the nearest of each repels
    groups = np.repeat(np.arange(10), 4)
    walled = dataclasses.replace(base, obstacle_groups=groups)
    cases.append(("walls of 4 discs", walled, GainsConfig()))
    cases.append(("eq13, eta 2, cutoff 1.5 m", walled,
                  GainsConfig(attraction="eq13", d_goal=1.5, eta=2.0, repulsion_cutoff=1.5, repulsion_length=0.7)))
    at_goal = dataclasses.replace(base, goal=base.position.copy())
    cases.append(("at the goal", at_goal, GainsConfig()))
    cases.append(("unit velocity mode", base, GainsConfig(velocity_mode="unit")))
    for k in range(5):
        cases.append((f"random {k}", dataclasses.replace(base, position=rng.uniform(-3, 3, 2)), GainsConfig(xi=rng.uniform(0.2, 2))))
    return cases


@pytest.mark.parametrize("label, obs, gains", _field_cases(), ids=lambda x: x if isinstance(x, str) else "")
def test_compiled_iapf_field_equals_the_numpy_field(label, obs, gains):
    from research.maths import fields_kernel as apf_compiled
    from research.maths.potential_fields import field_step

    ref_cmd, ref = field_step(obs, gains)
    cmd, got = apf_compiled.field_step(obs, gains)
    scale = max(1.0, float(np.abs(ref.repulsive).max()))
    # same formulas and order of summation; exp from another libm: a few ulps
    np.testing.assert_allclose(got.attractive, ref.attractive, rtol=0, atol=1e-15)
    np.testing.assert_allclose(got.repulsive, ref.repulsive, rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(cmd, ref_cmd, rtol=0, atol=1e-13)
    # the fused call IAPF-MVVO makes: the same field, and the reference's time to collision of its command
    cmd2, got2, ttc = apf_compiled.field_and_collision(obs, gains, 0.02)
    np.testing.assert_array_equal(cmd2, cmd)
    np.testing.assert_array_equal(got2.repulsive, got.repulsive)
    if obs.obstacle_centers.shape[0]:
        cones = vo.velocity_obstacles(obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii,
                                      obs.obstacle_velocities, margin=0.02)
        want = vo.time_to_collision(ref_cmd[None, :], cones)[0]
        assert (math.isinf(ttc) and math.isinf(want)) or math.isclose(ttc, want, rel_tol=1e-9)


@pytest.mark.parametrize("n, moving, horizon", [(0, False, math.inf), (3, True, math.inf), (100, False, math.inf),
                                                (100, True, math.inf), (1000, True, 10.0), (1000, True, math.inf)])
def test_compiled_picture_equals_the_reference_picture(n, moving, horizon):
    obs, _ = ps.scene(n, moving, seed=2)
    cfg = VOConfig(horizon=horizon)
    cones = vo.velocity_obstacles(obs.position, obs.radius, obs.obstacle_centers, obs.obstacle_radii,
                                  obs.obstacle_velocities, horizon=cfg.horizon, margin=cfg.margin)
    samples = vo.reachable_velocity_samples(obs.velocity, obs.max_speed, obs.max_accel, obs.dt,
                                            n_headings=cfg.n_headings, n_speeds=cfg.n_speeds)
    edges = cones.edge_directions()
    ref = (cones.apex, edges[:, 0], edges[:, 1], vo.rav_samples(samples, cones))
    got = vo_compiled.picture(obs.position, obs.velocity, obs.max_speed, obs.max_accel, obs.dt, obs.radius,
                              obs.obstacle_centers, obs.obstacle_radii, obs.obstacle_velocities, horizon=cfg.horizon,
                              margin=cfg.margin, n_headings=cfg.n_headings, n_speeds=cfg.n_speeds)
    if n >= 100:  # a crowd cuts samples (at N = 1000 all of them): the comparison can tell
        assert ref[3].shape[0] < samples.shape[0]
    for a, b in zip(got, ref):
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_compiled_picture_of_an_empty_rv_is_the_stop_velocity():
    # faster than max_speed + max_accel * dt: RV is empty, the one sample is the hardest braking
    v, p = np.array([1.0, 0.0]), np.zeros(2)
    _, _, _, rav = vo_compiled.picture(p, v, 0.5, 1.0, 0.1, 0.2, np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)),
                                       horizon=math.inf, margin=0.0, n_headings=8, n_speeds=2)
    np.testing.assert_allclose(rav, [[0.9, 0.0]], atol=1e-15)
