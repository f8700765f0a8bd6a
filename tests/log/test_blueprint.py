"""The viewer layout of a log (``research.log.writer.run_blueprint``) and the
drawing-only entities behind it, read back from the .rrd file: the blueprint
is the log's own and active, the map fits the scenario, panels exist only
for what was logged, the trail never shows the future, the bound is drawn
only where it is a path, and the velocity-space fills are the cones'
regions (brute-force oracles)."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from research.config import GainsConfig, GoalConfig, ObstacleConfig, RobotConfig, ScenarioConfig, SimConfig
from research.episode.metrics import PathBound
from research.episode.simulate import simulate
from research.log import writer as R
from research.log.reader import load_run
from research.log.writer import Recorder
from research.planners.apf import IAPF
from research.planners.base import Diagnostics, Forces, SADiagnostics, VODiagnostics
from research.world.scenario import build_scenario

DT = 0.05
STEPS = 40


def make_scenario(name: str = "tiny", moving: bool = False, bounds=None):
    return build_scenario(ScenarioConfig(
        name=name,
        robot=RobotConfig(start=[0.0, 0.0], radius=0.2, max_speed=0.5, max_accel=2.0),
        goal=GoalConfig(position=[3.0, 0.5], tolerance=0.1),
        obstacles=[ObstacleConfig(center=[1.5, 0.8], radius=0.3, velocity=[0.0, 0.2] if moving else [0.0, 0.0])],
        max_time=STEPS * DT,
        bounds=bounds,
    ))


class Hybrid:
    """A fake two-mode planner: forces in mode "a" (k < 10 and k >= 25),
    one VO cone in mode "b", SA diagnostics on 12 <= k < 20 when ``sa``."""

    modes = ("a", "b")
    can_escape = False

    def __init__(self, sa: bool = False, vo: bool = True) -> None:
        self.sa, self.vo = sa, vo
        self.name = "hybrid_sa" if sa else "hybrid"

    def reset(self, obs, rng):
        return 0

    def step(self, obs, k):
        to_goal = obs.goal - obs.position
        command = 0.4 * to_goal / np.linalg.norm(to_goal)
        mode = "b" if 10 <= k < 25 else "a"
        forces = vo = sa = None
        if mode == "a" or not self.vo:
            forces = Forces(attractive=to_goal / np.linalg.norm(to_goal), repulsive=np.array([0.01 * k, -0.2]))
        else:
            vo = VODiagnostics.of(apex=np.array([[0.1, 0.0]]), left=np.array([[1.0, 0.0]]),
                                  right=np.array([[0.0, 1.0]]), rav=np.array([[0.2, -0.2]]),
                                  goal_angle=0.2, half_angle=0.5, chosen=command, fallback="none")
        if self.sa and 12 <= k < 20:
            sa = SADiagnostics(temperature=0.9 ** (k - 12), cost=1.0 / k, candidate=np.full(2, np.nan),
                               candidate_cost=math.nan, accepted=False, waypoint=obs.position + 0.3)
        event = {10: "local_minimum", 25: "escaped"}.get(k) if self.vo else None
        return command, k + 1, Diagnostics(mode=mode, command=command, forces=forces, vo=vo, sa=sa, event=event)


def record(path: Path, planner, scenario=None, bound=None, chunk_steps: int = 2000) -> Path:
    scenario = scenario or make_scenario()
    rec = Recorder.for_run(path, scenario=scenario, planner=planner, seed=0, dt=DT,
                           config_yaml=f"{planner.name} {scenario.name}", chunk_steps=chunk_steps, bound=bound)
    simulate(scenario, planner, SimConfig(dt=DT), np.random.default_rng(0), sink=rec)
    return path


pytestmark = pytest.mark.usefixtures("strict_rerun")  # bad data raises instead of warning


@pytest.fixture(scope="module")
def hybrid_log(tmp_path_factory) -> Path:
    return record(tmp_path_factory.mktemp("hybrid") / "episode.rrd", Hybrid())


# --------------------------------------------------------------------------
# reading a log's blueprint back
# --------------------------------------------------------------------------


def blueprint_entities(path: Path) -> dict[str, dict]:
    """The blueprint store of a log: entity path -> {component: arrow value
    of its last row}."""
    reader = RrdReader(path)
    (store,) = reader.blueprints()
    out: dict[str, dict] = {}
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name not in ("rerun.controls.RowId", "blueprint", "log_time"):
                out.setdefault(chunk.entity_path.lstrip("/"), {})[name] = batch.column(name)[len(batch) - 1]
    return out


def views(path: Path) -> dict[str, dict]:
    """View name -> {"class", "origin", "contents", and its properties by
    archetype name, and "overrides": entity -> components}."""
    entities = blueprint_entities(path)
    out = {}
    for entity, comps in entities.items():
        if "ViewBlueprint:display_name" not in comps:
            continue
        view = {"class": comps["ViewBlueprint:class_identifier"].as_py()[0],
                "origin": comps["ViewBlueprint:space_origin"].as_py()[0], "overrides": {}}
        prefix = entity + "/"
        for sub, sub_comps in entities.items():
            if sub == prefix + "ViewContents":
                view["contents"] = sub_comps["ViewContents:query"].as_py()
            elif sub.startswith(prefix + "ViewContents/overrides/"):
                target = "/" + sub[len(prefix + "ViewContents/overrides/"):].removesuffix("/visualizers")
                view["overrides"][target] = sub_comps
            elif sub.startswith(prefix):
                view[sub[len(prefix):]] = sub_comps
        out[comps["ViewBlueprint:display_name"].as_py()[0]] = view
    return out


def map_view(path: Path) -> dict:
    (view,) = [v for name, v in views(path).items() if name.startswith("map")]
    return view


def velocity_views(names) -> set[str]:
    return {n for n in names if n.startswith(("velocity space", "reachable velocities"))}


def boundaries(union) -> list[tuple[str, int | None]]:
    """TimeRangeBoundary values of the blueprint store (a dense union array):
    (kind, value) each. From the array's type codes: a pyarrow union scalar
    reports 0 for the null-typed Infinite variant."""
    kinds = {1: "cursor_relative", 2: "absolute", 3: "infinite"}
    return [(kinds[c], None if c == 3 else union.field(c)[o].as_py())
            for c, o in zip(union.type_codes.to_pylist(), union.offsets.to_pylist())]


def rerun_cli() -> str:
    exe = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
    assert Path(exe).exists(), "the rerun CLI is not installed next to python"
    return exe


def activation_commands(path: Path) -> list[str]:
    """The file's BlueprintActivationCommand lines (``rerun rrd print``: the
    Python reader does not expose them)."""
    out = subprocess.run([rerun_cli(), "rrd", "print", str(path)], capture_output=True, text=True, check=True).stdout
    return re.findall(r"BlueprintActivationCommand\(.*\)", out)


# --------------------------------------------------------------------------
# the blueprint is the log's own, and active
# --------------------------------------------------------------------------


def test_the_log_has_its_own_application_id_and_an_active_blueprint(hybrid_log):
    reader = RrdReader(hybrid_log)
    app = R.application_id_for("tiny", "hybrid")
    assert app == "research-tiny-hybrid"
    assert [s.application_id for s in reader.recordings()] == [app]
    assert [s.application_id for s in reader.blueprints()] == [app]
    (command,) = activation_commands(hybrid_log)
    assert f'StoreId(Blueprint, "{app}"' in command and "make_active: true" in command


def test_scenarios_and_planners_get_different_application_ids():
    ids = {R.application_id_for(s, p) for s in ("two_static", "gravity_imbalance") for p in ("iapf", "iapf_mvvo")}
    assert len(ids) == 4
    # rerun renames ids with other characters (and appends a hash): none here
    assert R.application_id_for("my scene/2", "vo.mv") == "research-my_scene_2-vo_mv"


# --------------------------------------------------------------------------
# the map
# --------------------------------------------------------------------------


@pytest.mark.parametrize("bounds", [None, [-2.0, -3.0, 6.0, 1.0]])
def test_the_map_shows_the_scenarios_bounds_with_a_margin(tmp_path, bounds):
    sc = make_scenario(bounds=bounds)
    path = record(tmp_path / "episode.rrd", Hybrid(), sc)
    (shown,) = map_view(path)["VisualBounds2D"]["VisualBounds2D:range"].as_py()
    xmin, ymin, xmax, ymax = sc.bounds
    margin = R.MAP_MARGIN * max(xmax - xmin, ymax - ymin)
    # the map view's origin is the root, where the y axis is flipped
    np.testing.assert_allclose(shown["x_range"], [xmin - margin, xmax + margin])
    np.testing.assert_allclose(shown["y_range"], [-(ymax + margin), -(ymin - margin)])
    assert margin > 0.0


def trail_segments(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(steps (S,), segments (S, 2, 2)) of ``world/trail``, by step."""
    steps, strips = [], []
    for chunk in RrdReader(path).stream(store=RrdReader(path).recordings()[0]):
        if chunk.entity_path.lstrip("/") != R.TRAIL or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        steps += batch.column(R.STEP).to_pylist()
        strips += batch.column("LineStrips2D:strips").to_pylist()
    order = np.argsort(steps)
    segs = np.array([strips[i] for i in order], dtype=float).reshape(-1, 2, 2)
    return np.asarray(steps)[order], segs


@pytest.mark.parametrize("chunk_steps", [2000, 7])
def test_the_trail_up_to_step_k_is_the_path_p0_to_pk(tmp_path, chunk_steps):
    """The trail's segments logged up to step k join p_0 .. p_k, and the map
    shows exactly those: its time range on the trail ends at the cursor."""
    path = record(tmp_path / "episode.rrd", Hybrid(), chunk_steps=chunk_steps)
    positions = load_run(path).positions.astype(np.float32).astype(float)
    steps, segs = trail_segments(path)
    np.testing.assert_array_equal(steps, np.arange(len(positions)))
    np.testing.assert_array_equal(segs[:, 1], positions)  # segment k ends at p_k
    np.testing.assert_array_equal(segs[1:, 0], positions[:-1])  # and starts at p_{k-1}
    np.testing.assert_array_equal(segs[0, 0], positions[0])
    for k in (0, 5, len(positions) - 1):
        visible = np.unique(segs[: k + 1].reshape(-1, 2), axis=0)
        np.testing.assert_array_equal(visible, np.unique(positions[: k + 1], axis=0))

    overrides = map_view(path)["overrides"]
    ranges = overrides[f"/{R.TRAIL}"]["VisibleTimeRanges:ranges"].values
    span = ranges.field("range")
    got = dict(zip(ranges.field("timeline").to_pylist(),
                   zip(boundaries(span.field("start")), boundaries(span.field("end")))))
    assert got == {t: (("infinite", None), ("cursor_relative", 0)) for t in (R.SIM_TIME, R.STEP)}
    # the whole path stays in the file, hidden on the map
    assert overrides[f"/{R.PATH}"]["EntityBehavior:visible"].as_py() == [False]


def entity_paths(path: Path) -> set[str]:
    reader = RrdReader(path)
    return {c.entity_path.lstrip("/") for c in reader.stream(store=reader.recordings()[0])}


def test_the_bound_is_drawn_only_where_it_is_a_path(tmp_path):
    sc = make_scenario()
    line = np.array([sc.start, sc.goal])
    straight = record(tmp_path / "a.rrd", IAPF(GainsConfig()), sc, bound=PathBound(3.0, "straight_line", line))
    shortest = record(tmp_path / "b.rrd", IAPF(GainsConfig()), sc, bound=PathBound(3.0, "shortest_path", line))
    assert R.OPTIMAL_PATH not in entity_paths(straight)
    assert R.OPTIMAL_PATH in entity_paths(shortest)
    assert "shortest path" in next(n for n in views(shortest) if n.startswith("map"))
    assert "shortest path" not in next(n for n in views(straight) if n.startswith("map"))
    assert load_run(straight).properties["optimal_path_kind"] == "straight_line"  # the length is still there


# --------------------------------------------------------------------------
# the panels follow what was logged
# --------------------------------------------------------------------------


def test_a_planner_without_sa_or_vo_gets_neither_panel(tmp_path):
    path = record(tmp_path / "episode.rrd", IAPF(GainsConfig()))
    names = set(views(path))
    assert not any("SA" in n for n in names)
    assert not velocity_views(names)
    assert not any(n.startswith("mode") for n in names)  # one mode: a constant line
    assert any(n.startswith("|F|") for n in names)
    assert not any(n.startswith("events") for n in names)  # no switch, no collision


def test_a_planner_with_sa_and_vo_gets_their_panels(tmp_path, hybrid_log):
    names = set(views(record(tmp_path / "episode.rrd", Hybrid(sa=True))))
    assert {"SA cost C (eq. 17)", "mode (0 = a, 1 = b)"} <= names
    assert len(velocity_views(names)) == 2 and any(n.startswith("events") for n in names)
    assert not any("SA" in n for n in views(hybrid_log))


def test_every_time_series_spans_the_whole_episode(hybrid_log):
    """Unbounded at both ends: the timeline's whole range, the same on every
    panel and on either timeline (absolute seconds would read as steps)."""
    series = [v for v in views(hybrid_log).values() if v["class"] == "TimeSeries"]
    assert len(series) >= 4
    for view in series:
        span = view["TimeAxis"]["TimeAxis:view_range"].values
        assert boundaries(span.field("start")) == boundaries(span.field("end")) == [("infinite", None)]
        assert view["PlotLegend"]["PlotLegend:visible"].as_py() == [False]


def test_the_speed_axis_is_zero_to_max_speed_plus_headroom(hybrid_log):
    (axis,) = views(hybrid_log)["speed [m/s]"]["ScalarAxis"]["ScalarAxis:range"].as_py()
    np.testing.assert_allclose(axis, [0.0, 0.5 * (1 + R.SERIES_HEADROOM)])


@pytest.mark.parametrize("chunk_steps", [2000, 7])
def test_series_get_a_clear_where_their_quantity_stops_and_readers_see_only_values(tmp_path, chunk_steps):
    """Forces stop at k = 10 (mode b) and come back at 25: one Clear at 10
    (a gap in the plot, not a line across), also when the stretch spans
    chunks, and the reader's series keep the steps with forces only."""
    hybrid_log = record(tmp_path / "episode.rrd", Hybrid(), chunk_steps=chunk_steps)
    reader = RrdReader(hybrid_log)
    clears = []
    for chunk in reader.stream(store=reader.recordings()[0]):
        batch = chunk.to_record_batch()
        if chunk.entity_path.lstrip("/") == R.SERIES_FORCE["total"] and "Clear:is_recursive" in batch.schema.names:
            clears += batch.column(R.STEP).to_pylist()
    assert clears == [10, STEPS]  # the last frame takes no decision
    steps, values = load_run(hybrid_log).series[R.SERIES_FORCE["total"]]
    np.testing.assert_array_equal(steps, [*range(10), *range(25, STEPS)])
    assert np.isfinite(values).all()


# --------------------------------------------------------------------------
# the velocity views: cameras and fills
# --------------------------------------------------------------------------


def test_the_velocity_window_holds_every_reachable_velocity():
    for v_max, reach in [(0.5, 0.05), (1.0, 0.5), (0.3, 1.0)]:
        half = R.velocity_window(v_max, reach)
        assert half >= v_max + reach and half >= 1.25 * v_max
        assert R.reach_window(v_max, reach) >= reach or R.reach_window(v_max, reach) == half


def test_the_cameras_image_is_the_window(hybrid_log):
    """A point on the window's border projects onto the image's border."""
    half = R.velocity_window(0.5, 2.0 * DT)
    transform, pinhole = R.velocity_camera(half)
    f = pinhole.image_from_camera.as_arrow_array().to_pylist()[0][0]  # column-major: f_x first
    height = transform.translation.as_arrow_array().to_pylist()[0][2]
    assert f * half / height == pytest.approx(R.IMAGE_SIZE / 2)
    origins = {v["origin"] for v in views(hybrid_log).values()}
    assert {f"/{R.VELOCITY_CAMERA}", f"/{R.REACH_CAMERA}"} <= origins


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z of the 2D cross product, broadcast over leading axes."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def inside_triangle(points: np.ndarray, tri: np.ndarray) -> np.ndarray:
    a, b, c = tri
    def side(p, q):
        return (q[0] - p[0]) * (points[:, 1] - p[1]) - (q[1] - p[1]) * (points[:, 0] - p[0])
    s1, s2, s3 = side(a, b), side(b, c), side(c, a)
    return ((s1 >= 0) & (s2 >= 0) & (s3 >= 0)) | ((s1 <= 0) & (s2 <= 0) & (s3 <= 0))


def covered(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    out = np.zeros(len(points), bool)
    for t in triangles:
        out |= inside_triangle(points, t)
    return out


def test_clip_to_square_by_hand():
    """The triangle (0,0), (4,0), (0,4) in the square |x|, |y| <= 1 is the
    unit square's quarter [0,1]^2: four vertices, area 1."""
    polygons, counts = R.clip_to_square(np.array([[[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]]]), 1.0)
    triangles, per = R.fan_triangles(polygons, counts)
    corners = {tuple(np.round(p, 12)) for p in polygons[0, : counts[0]]}
    assert {(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)} == corners
    area = 0.5 * np.abs(cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])).sum()
    assert area == pytest.approx(1.0) and per[0] == len(triangles)
    # a triangle that misses the square gives no triangle
    polygons, counts = R.clip_to_square(np.array([[[3.0, 3.0], [4.0, 3.0], [3.0, 4.0]]]), 1.0)
    assert counts[0] < 3 and len(R.fan_triangles(polygons, counts)[0]) == 0


def test_the_cone_fill_is_the_cone_inside_the_square_brute_force():
    """Dense samples of the square: inside the filled triangles exactly when
    inside the (infinite) cone, for random cones with apexes in and out."""
    rng = np.random.default_rng(1)
    half = 1.0
    g = np.linspace(-half, half, 121)
    points = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    for _ in range(30):
        apex = rng.uniform(-1.6, 1.6, 2)
        angle, width = rng.uniform(0, 2 * np.pi), rng.uniform(0.05, 2.8)
        left = np.array([math.cos(angle + width / 2), math.sin(angle + width / 2)])
        right = np.array([math.cos(angle - width / 2), math.sin(angle - width / 2)])
        tri = R.cone_triangles(apex[None], left[None], right[None], half)
        triangles, _ = R.fan_triangles(*R.clip_to_square(tri, half))
        rel = points - apex
        in_cone = (cross(right, rel) >= 0) & (cross(rel, left) >= 0)  # between right and left, ccw
        got = covered(points, triangles)
        # samples on an edge may fall either way
        on_edge = (np.abs(cross(right, rel)) < 1e-9) | (np.abs(cross(rel, left)) < 1e-9)
        assert np.array_equal(got[~on_edge], in_cone[~on_edge])


def test_ray_segments_by_hand():
    seg, hit = R.ray_segments(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 0.0], [0.5, 0.5]]),
                              np.array([[1.0, 0.0], [-1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), 1.0)
    assert hit.tolist() == [True, True, False, True]
    np.testing.assert_allclose(seg[0], [[0, 0], [1, 0]])
    np.testing.assert_allclose(seg[1], [[1, 0], [-1, 0]])  # enters from outside
    np.testing.assert_allclose(seg[3], [[0.5, 0.5], [0.5, 1.0]])


def test_a_vo_frame_logs_its_fill_and_a_frame_without_cones_clears_it(hybrid_log):
    reader = RrdReader(hybrid_log)
    rows = {}
    for chunk in reader.stream(store=reader.recordings()[0]):
        if chunk.entity_path.lstrip("/") == R.DANGEROUS and not chunk.is_static:
            batch = chunk.to_record_batch()
            lengths = batch.column("Mesh3D:vertex_positions").value_lengths().to_pylist()
            rows.update(zip(batch.column(R.STEP).to_pylist(), lengths))
    assert set(rows) == set(range(10, 26))  # VO frames 10..24, cleared at 25
    assert rows[25] == 0 and all(rows[k] > 0 and rows[k] % 3 == 0 for k in range(10, 25))


def test_the_fills_are_the_same_clipped_in_blocks(tmp_path, monkeypatch, hybrid_log):
    """A chunk's cones are clipped in blocks of FILL_BLOCK: blocks of 2 log
    the same meshes and edges as blocks larger than the chunk."""
    def fills(path):
        reader = RrdReader(path)
        out = {}
        for chunk in reader.stream(store=reader.recordings()[0]):
            if chunk.entity_path.lstrip("/") in (R.DANGEROUS, R.CONE_EDGES) and not chunk.is_static:
                batch = chunk.to_record_batch()
                data = [n for n in batch.schema.names if n.startswith(("Mesh3D:vertex_positions", "LineStrips2D:strips"))]
                out[chunk.entity_path] = [batch.column(n).to_pylist() for n in data]
        return out

    monkeypatch.setattr(R, "FILL_BLOCK", 2)
    blocked = fills(record(tmp_path / "episode.rrd", Hybrid()))
    assert blocked == fills(hybrid_log) and len(blocked) == 2 and all(blocked.values())


def test_disc_and_ring_fills_cover_their_regions():
    rng = np.random.default_rng(2)
    points = rng.uniform(-2.0, 2.0, (4000, 2))
    r = np.hypot(points[:, 0], points[:, 1])
    segments = 96
    inner_poly = math.cos(math.pi / segments)  # the fans are inscribed polygons
    disc = covered(points, R.disc_triangles(1.0, segments))
    assert disc[r < inner_poly].all() and not disc[r > 1.0].any()
    ring = covered(points, R.ring_triangles(1.0, 1.8, segments))
    assert ring[(r > 1.0) & (r < 1.8 * inner_poly)].all() and not ring[(r < inner_poly) | (r > 1.8)].any()
