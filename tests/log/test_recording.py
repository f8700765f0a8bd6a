"""The .rrd writer and reader: round trip, metrics, determinism, failure modes."""

from __future__ import annotations

import dataclasses
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from research.log import writer as R
from research.config import GainsConfig, GoalConfig, ObstacleConfig, RobotConfig, ScenarioConfig, SimConfig, WallConfig
from research.log.reader import LogError, RunLog, find_runs, load_run, metrics_from_log
from research.episode.metrics import episode_metrics
from research.planners.base import Diagnostics, Forces, SADiagnostics, VODiagnostics
from research.log.writer import Recorder, cone_strips, recording_id_for, wedge_strip
from research.world.scenario import build_scenario
from research.episode.simulate import simulate

DT = 0.05
STEPS = 49  # 50 frames: max_time = 2.45 s


def make_scenario(obstacles: bool = True):
    return build_scenario(
        ScenarioConfig(
            name="tiny",
            robot=RobotConfig(start=[0.0, 0.0], radius=0.2, max_speed=0.5, max_accel=2.0),
            goal=GoalConfig(position=[3.0, 0.5], tolerance=0.1),
            obstacles=[
                ObstacleConfig(center=[1.5, 0.8], radius=0.3),
                ObstacleConfig(center=[2.5, -1.0], radius=0.2, velocity=[0.0, 0.3]),
            ]
            if obstacles
            else [],
            walls=[WallConfig(start=[-1.0, -1.5], end=[1.0, -1.5], radius=0.1)] if obstacles else [],
            max_time=STEPS * DT,
        )
    )


class Scripted:
    """A fake two-mode planner whose diagnostics exercise every entity.

    Mode "a" (k < 15 and k >= 30) returns forces; mode "b" returns a VO
    picture with k % 3 cones and RAV samples on even steps only (so rows with
    0 instances occur); SA diagnostics on 20 <= k < 36, with a candidate drawn
    (from the run's rng) on even steps. Switches at k = 15 and k = 30.
    """

    name = "scripted"
    modes = ("a", "b")
    can_escape = False

    def reset(self, obs, rng):
        return (0, rng)

    def step(self, obs, state):
        k, rng = state
        to_goal = obs.goal - obs.position
        command = 0.4 * to_goal / np.linalg.norm(to_goal)
        mode = "b" if 15 <= k < 30 else "a"
        event = {15: "local_minimum", 30: "escaped"}.get(k)
        forces = vo = sa = None
        if mode == "a":
            forces = Forces(attractive=to_goal / np.linalg.norm(to_goal), repulsive=np.array([0.01 * k, -0.2]))
        else:
            m = k % 3
            angles = np.linspace(0.0, 1.0, m)
            vo = VODiagnostics.of(
                apex=np.column_stack([0.1 * np.arange(m), np.full(m, -0.05)]),
                left=np.column_stack([np.cos(angles), np.sin(angles)]),
                right=np.column_stack([np.cos(angles + 0.3), np.sin(angles + 0.3)]),
                rav=rng.uniform(-0.5, 0.5, size=(5, 2)) if k % 2 == 0 else np.zeros((0, 2)),
                goal_angle=float(np.arctan2(to_goal[1], to_goal[0])),
                half_angle=1.0,
                chosen=command,
                fallback="widened" if k % 4 == 0 else "none",
            )
        if 20 <= k < 36:
            drawn = k % 2 == 0
            sa = SADiagnostics(
                temperature=0.9 ** (k - 20),
                cost=1.0 / k,
                candidate=obs.position + rng.uniform(-0.5, 0.5, 2) if drawn else np.full(2, np.nan),
                candidate_cost=0.5 if drawn else math.nan,
                accepted=drawn and k % 4 == 0,
                waypoint=obs.position + np.array([0.3, 0.1]),
            )
        return command, (k + 1, rng), Diagnostics(mode=mode, command=command, forces=forces, vo=vo, sa=sa, event=event)


class Tee:
    """A sink that keeps every frame and passes it on."""

    def __init__(self, sink):
        self.sink, self.frames = sink, []

    def record(self, frame):
        self.frames.append(frame)
        self.sink.record(frame)

    def close(self, episode):
        self.sink.close(episode)


def config_text(seed: int) -> str:
    return f"planner: scripted\nscenario: tiny\nseed: {seed}\n"


def recorder(path: Path, scenario, planner, seed=0, chunk_steps=2000) -> Recorder:
    text = config_text(seed)
    return Recorder(
        path,
        scenario=scenario,
        modes=planner.modes,
        properties={"planner": planner.name, "seed": seed, "dt": DT},
        config_yaml=text,
        recording_id=recording_id_for(text),
        chunk_steps=chunk_steps,
    )


def run(tmp: Path, planner=None, seed=0, chunk_steps=2000, obstacles=True):
    """Simulate with a recorder; (episode, frames, path of the log)."""
    planner = planner or Scripted()
    sc = make_scenario(obstacles)
    path = tmp / "episode.rrd"
    tee = Tee(recorder(path, sc, planner, seed, chunk_steps))
    ep = simulate(sc, planner, SimConfig(dt=DT), np.random.default_rng(seed), seed=seed, sink=tee)
    return ep, tee.frames, path


def rerun_cli() -> str:
    exe = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
    assert Path(exe).exists(), "the rerun CLI is not installed next to python"
    return exe


def f32(a) -> np.ndarray:
    """What rerun stores for drawn geometry: float32, read back as float64."""
    return np.asarray(a, dtype=np.float32).astype(np.float64)


pytestmark = pytest.mark.usefixtures("strict_rerun")  # bad data raises instead of warning


@pytest.fixture(scope="module")
def scripted(tmp_path_factory):
    ep, frames, path = run(tmp_path_factory.mktemp("scripted"))
    return ep, frames, path, load_run(path)


# --------------------------------------------------------------------------
# pure drawing helpers, by hand
# --------------------------------------------------------------------------


def test_cone_strip_is_the_closed_triangle_apex_left_right():
    s = cone_strips(np.array([[1.0, 2.0]]), np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]]), 3.0)
    assert s.shape == (1, 4, 2)
    np.testing.assert_array_equal(s[0], [[1, 2], [4, 2], [1, 5], [1, 2]])


def test_wedge_strip_spans_goal_angle_plus_minus_half_angle_at_max_speed():
    w = wedge_strip(math.pi / 2, math.pi / 4, 2.0, segments=2)
    r = 2.0 / math.sqrt(2.0)
    np.testing.assert_allclose(w, [[0, 0], [r, r], [0, 2], [-r, r], [0, 0]], atol=1e-12)


def test_recording_id_is_a_deterministic_uuid5_of_the_config():
    assert recording_id_for("a: 1\n") == recording_id_for("a: 1\n")
    assert recording_id_for("a: 1\n") != recording_id_for("a: 2\n")
    assert recording_id_for("x")[14] == "5"  # uuid version digit


# --------------------------------------------------------------------------
# round trip
# --------------------------------------------------------------------------


def test_the_scripted_episode_exercises_every_entity(scripted):
    ep, frames, _, log = scripted
    assert ep.steps == STEPS and len(frames) == STEPS + 1
    assert {e[1] for e in ep.events} == {"a", "b"}
    assert set(log.vo) and set(log.sa) and all(len(s) for s, *_ in log.forces.values())


def test_world_state_round_trips_exactly(scripted):
    ep, frames, _, log = scripted
    assert isinstance(log, RunLog)
    np.testing.assert_array_equal(log.steps, np.arange(ep.steps + 1))
    np.testing.assert_array_equal(log.times, ep.times)
    np.testing.assert_array_equal(log.positions, ep.positions)
    np.testing.assert_array_equal(log.velocities, ep.velocities)
    np.testing.assert_array_equal(log.clearance, ep.clearance)
    np.testing.assert_array_equal(log.distance_to_goal, ep.distance_to_goal)
    np.testing.assert_array_equal(log.mode_index, ep.mode_index)
    sc = make_scenario()
    np.testing.assert_array_equal(log.goal, sc.goal)
    np.testing.assert_array_equal(log.obstacle_radii, sc.obstacle_radii)
    np.testing.assert_array_equal(log.obstacle_from_wall, sc.from_wall)
    assert log.robot_radius == sc.robot_radius and log.goal_tolerance == sc.goal_tolerance
    # obstacles move (one of them), and come back at float32 precision
    expected = np.stack([f.obstacle_centers for f in frames])
    assert expected.shape == (ep.steps + 1, sc.n_obstacles, 2)
    assert not np.array_equal(expected[0], expected[-1])
    np.testing.assert_array_equal(log.obstacle_positions, f32(expected))


def test_run_metadata_round_trips(scripted):
    ep, _, _, log = scripted
    assert (log.planner, log.scenario, log.seed, log.dt, log.modes, log.outcome) == (
        ep.planner, ep.scenario, ep.seed, ep.dt, ep.modes, ep.outcome,
    )
    assert log.config_yaml == config_text(0)
    assert log.recording_id == recording_id_for(config_text(0))
    assert log.properties["modes"] == "a,b" and log.properties["planner"] == "scripted"
    assert log.properties["robot_radius"] == 0.2


def test_series_round_trip_and_skip_absent_steps(scripted):
    ep, frames, _, log = scripted
    k_all = np.arange(ep.steps + 1)
    s, v = log.series[R.SERIES_SPEED]
    np.testing.assert_array_equal(s, k_all)
    np.testing.assert_array_equal(v, np.hypot(*ep.velocities.T))
    s, v = log.series[R.SERIES_MODE]
    np.testing.assert_array_equal(v, ep.mode_index)
    forced = [f for f in frames if f.diagnostics is not None and f.diagnostics.forces is not None]
    s, v = log.series[R.SERIES_FORCE["total"]]
    np.testing.assert_array_equal(s, [f.step for f in forced])
    np.testing.assert_array_equal(v, [np.hypot(*f.diagnostics.forces.total) for f in forced])
    s, v = log.series[R.SERIES_SA_ACCEPTED]
    drawn = [f for f in frames if f.diagnostics is not None and f.diagnostics.sa is not None
             and np.isfinite(f.diagnostics.sa.candidate).all()]
    np.testing.assert_array_equal(s, [f.step for f in drawn])
    np.testing.assert_array_equal(v, [float(f.diagnostics.sa.accepted) for f in drawn])
    assert v.min() == 0.0 and v.max() == 1.0


def test_forces_and_command_round_trip_at_their_steps(scripted):
    _, frames, _, log = scripted
    decided = [f for f in frames if f.diagnostics is not None]
    forced = [f for f in decided if f.diagnostics.forces is not None]
    assert 0 < len(forced) < len(decided)  # absent in mode b and on the last frame
    for name in ("attractive", "repulsive", "total"):
        steps, origins, vectors = log.forces[name]
        np.testing.assert_array_equal(steps, [f.step for f in forced])
        np.testing.assert_array_equal(origins, f32([f.position for f in forced]))
        np.testing.assert_array_equal(vectors, f32([getattr(f.diagnostics.forces, name) for f in forced]))
    steps, vectors = log.command
    np.testing.assert_array_equal(steps, [f.step for f in decided])
    np.testing.assert_array_equal(vectors, f32([f.diagnostics.command for f in decided]))


def test_vo_frames_round_trip_with_their_cones_and_rav(scripted):
    _, frames, _, log = scripted
    vo = {f.step: f.diagnostics.vo for f in frames if f.diagnostics is not None and f.diagnostics.vo is not None}
    assert sorted(log.vo) == sorted(vo)
    assert {len(d.apex) for d in vo.values()} == {0, 1, 2}
    for k, d in vo.items():
        got = log.vo[k]
        np.testing.assert_array_equal(got.cones, f32(cone_strips(d.apex, d.left, d.right, R.CONE_LENGTH * 0.5)))
        np.testing.assert_array_equal(got.rav, f32(d.rav).reshape(-1, 2))
        np.testing.assert_array_equal(got.chosen, f32(d.chosen))
        np.testing.assert_array_equal(got.wedge, f32(wedge_strip(d.goal_angle, d.half_angle, 0.5)))
        assert got.fallback == d.fallback


def test_sa_frames_round_trip(scripted):
    _, frames, _, log = scripted
    sa = {f.step: f.diagnostics.sa for f in frames if f.diagnostics is not None and f.diagnostics.sa is not None}
    assert sorted(log.sa) == sorted(sa)
    for k, d in sa.items():
        got = log.sa[k]
        assert (got.temperature, got.cost, got.accepted) == (d.temperature, d.cost, d.accepted)
        np.testing.assert_array_equal(got.waypoint, f32(d.waypoint))
        np.testing.assert_array_equal(got.candidate, f32(d.candidate))  # NaN == NaN here


def test_events_name_the_previous_mode_and_the_reason(scripted):
    ep, _, _, log = scripted
    assert log.events == [(15, "a -> b: local_minimum"), (30, "b -> a: escaped")]
    assert [(k, text.split(" -> ")[1].split(":")[0], text.split(": ")[1]) for k, text in log.events] == ep.events


def test_absent_entities_get_one_empty_row_that_clears_them(scripted):
    """Forces vanish at k = 15 (mode b): the viewer must see an empty row
    there, and no rows on the following absent steps."""
    _, _, path, _ = scripted
    from research.log.reader import _open, _Store

    _, chunks = _open(path)
    store = _Store()
    for c in chunks:
        store.add(c)
    steps, column = store.temporal(R.FORCES["total"], "Arrows2D:vectors")
    lengths = dict(zip(steps.tolist(), column.value_lengths().to_pylist()))
    assert lengths[14] == 1 and lengths[15] == 0 and 16 not in lengths and lengths[30] == 1
    assert lengths[STEPS] == 0  # the last frame takes no decision
    steps, column = store.temporal(R.VO_CONES, "LineStrips2D:strips")
    assert 0 in column.value_lengths().to_pylist()


# --------------------------------------------------------------------------
# metrics
# --------------------------------------------------------------------------


def without_compute(m: dict) -> dict:
    return {k: v for k, v in m.items() if k != "step_compute_us"}


def test_metrics_from_the_log_equal_the_episode_metrics(scripted):
    ep, _, _, log = scripted
    from_log = metrics_from_log(log)
    assert from_log["step_compute_us"] is None
    assert without_compute(from_log) == without_compute(episode_metrics(ep, scenario=make_scenario()))
    assert from_log["mode_switches"] == 2 and from_log["min_clearance"] is not None


def test_metrics_without_obstacles_keep_infinite_clearance(tmp_path):
    ep, _, path = run(tmp_path, obstacles=False)
    log = load_run(path)
    assert np.all(np.isinf(log.clearance)) and log.obstacle_positions.shape == (ep.steps + 1, 0, 2)
    assert R.SERIES_CLEARANCE not in log.series
    assert without_compute(metrics_from_log(log)) == without_compute(
        episode_metrics(ep, scenario=make_scenario(obstacles=False)))
    assert metrics_from_log(log)["min_clearance"] is None


def test_an_iapf_episode_round_trips_with_its_metrics(tmp_path):
    from research.planners.apf import IAPF

    planner = IAPF(GainsConfig())
    ep, frames, path = run(tmp_path, planner=planner)
    log = load_run(path)
    assert log.planner == "iapf" and log.modes == ("iapf",)
    np.testing.assert_array_equal(log.positions, ep.positions)
    repulsive = f32([f.diagnostics.forces.repulsive for f in frames[:-1]])
    np.testing.assert_array_equal(log.forces["repulsive"][2], repulsive)
    assert log.vo == {} and log.sa == {} and log.events == []
    assert without_compute(metrics_from_log(log)) == without_compute(episode_metrics(ep, scenario=make_scenario()))


# --------------------------------------------------------------------------
# determinism, verification
# --------------------------------------------------------------------------


def test_same_inputs_give_files_rerun_compares_equal(tmp_path):
    _, _, a = run(tmp_path / "a")
    _, _, b = run(tmp_path / "b")
    _, _, c = run(tmp_path / "c", seed=1)
    same = subprocess.run([rerun_cli(), "rrd", "compare", str(a), str(b)], capture_output=True, text=True)
    assert same.returncode == 0, same.stdout + same.stderr
    # the comparison can fail: another seed draws other RAV samples
    other = subprocess.run([rerun_cli(), "rrd", "compare", str(a), str(c)], capture_output=True, text=True)
    assert other.returncode == 1


def test_rerun_verifies_the_file_and_its_footer(scripted):
    _, _, path, _ = scripted
    out = subprocess.run([rerun_cli(), "rrd", "verify", str(path)], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


# --------------------------------------------------------------------------
# failure modes
# --------------------------------------------------------------------------


class Exploding(Scripted):
    def step(self, obs, state):
        if state[0] == 10:
            raise RuntimeError("planner bug")
        return super().step(obs, state)


def test_an_aborted_recorder_leaves_no_file(tmp_path):
    sc, planner = make_scenario(), Exploding()
    path = tmp_path / "episode.rrd"
    rec = recorder(path, sc, planner)
    with pytest.raises(RuntimeError, match="planner bug"):
        try:
            simulate(sc, planner, SimConfig(dt=DT), np.random.default_rng(0), sink=rec)
        except BaseException:
            rec.abort()
            raise
    assert not path.exists() and not rec.partial.exists()
    assert list(tmp_path.iterdir()) == []


def test_abort_after_close_keeps_the_finished_log(tmp_path, scripted):
    """run() aborts on any exception around the episode, which may come
    after the episode closed its log (an interrupt): nothing to undo then."""
    ep, frames, _, _ = scripted
    path = tmp_path / "episode.rrd"
    rec = recorder(path, make_scenario(), Scripted())
    for f in frames:
        rec.record(f)
    rec.close(ep)
    rec.abort()
    rec.abort()
    assert path.exists() and not rec.partial.exists()
    assert load_run(path).outcome == ep.outcome


def test_an_interrupt_while_the_log_starts_leaves_no_file(tmp_path, monkeypatch):
    """A Ctrl-C can land just after rerun has created the file, while the
    Recorder logs the config and the scenery (it did, 4 times in 10 when
    the signal came as the file appeared): the partial file goes too."""
    path = tmp_path / "episode.rrd"

    def interrupted(self, *args):
        assert self.partial.exists()  # rerun has created it
        raise KeyboardInterrupt

    monkeypatch.setattr(Recorder, "_log_start", interrupted)
    with pytest.raises(KeyboardInterrupt):
        recorder(path, make_scenario(), Scripted())
    assert list(tmp_path.iterdir()) == []


def test_an_interrupt_as_the_recorder_is_handed_back_leaves_no_file(tmp_path, monkeypatch):
    """The Ctrl-C can also land once the Recorder is made, before the run
    holds it (CPython looks for signals as a call returns): the run's
    cleanup removes the partial file it cannot abort. What is left is what
    an interrupted run leaves, its lock and job (tests/commands/test_outputs.py)."""
    from research.run import run
    from tests.conftest import compose_run

    made = Recorder.for_run.__func__

    def handed_back(cls, path, **kw):
        made(cls, path, **kw)
        assert R.partial_path(path).exists()  # rerun has created it
        raise KeyboardInterrupt

    monkeypatch.setattr(Recorder, "for_run", classmethod(handed_back))
    _, cfg = compose_run(["scenario=two_static", "planner=apf", "log.enabled=true"])
    with pytest.raises(KeyboardInterrupt):
        run(cfg, tmp_path / "run", "scenario: two_static\n")
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == [".run.lock", "job.json"]


def test_an_atomic_write_that_fails_leaves_no_temporary_file(tmp_path, monkeypatch):
    from research.episode import metrics

    target = tmp_path / "metrics.json"
    monkeypatch.setattr(metrics.os, "replace", lambda *a: (_ for _ in ()).throw(KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        metrics.write_json_atomic(target, {"a": 1})
    assert list(tmp_path.iterdir()) == []


def test_a_recorder_given_the_wrong_episode_aborts(tmp_path, scripted):
    ep, frames, _, _ = scripted
    path = tmp_path / "episode.rrd"
    rec = recorder(path, make_scenario(), Scripted())
    for f in frames[:10]:
        rec.record(f)
    with pytest.raises(RuntimeError, match="10 frames"):
        rec.close(ep)
    assert list(tmp_path.iterdir()) == []


def test_an_unfinished_file_raises_log_error(tmp_path, scripted):
    _, frames, _, _ = scripted
    rec = recorder(tmp_path / "episode.rrd", make_scenario(), Scripted(), chunk_steps=7)
    for f in frames[:20]:
        rec.record(f)
    rec.rec.flush()  # two chunks on disk, no footer
    assert rec.partial.stat().st_size > 0
    with pytest.raises(LogError, match="footer"):
        load_run(rec.partial)
    rec.abort()


@pytest.mark.parametrize("content", [b"", b"not an rrd file" * 10, "truncated"])
def test_garbage_or_truncated_files_raise_log_error(tmp_path, scripted, content):
    _, _, good, _ = scripted
    bad = tmp_path / "episode.rrd"
    bad.write_bytes(good.read_bytes()[: good.stat().st_size // 2] if content == "truncated" else content)
    with pytest.raises(LogError) as info:
        load_run(bad)
    assert info.value.path == bad


def test_a_missing_file_raises_log_error(tmp_path):
    with pytest.raises(LogError, match="no such file"):
        load_run(tmp_path / "episode.rrd")


def test_find_runs_skips_partial_files(tmp_path, scripted):
    _, _, good, _ = scripted
    for d in ("x/1", "x/2", "y"):
        (tmp_path / d).mkdir(parents=True)
    shutil.copy(good, tmp_path / "x/1/episode.rrd")
    shutil.copy(good, tmp_path / "y/episode.rrd")
    shutil.copy(good, tmp_path / "x/2/episode.rrd.partial")
    assert find_runs(tmp_path) == [tmp_path / "x/1/episode.rrd", tmp_path / "y/episode.rrd"]


# --------------------------------------------------------------------------
# chunking
# --------------------------------------------------------------------------


def assert_same_log(a: RunLog, b: RunLog) -> None:
    for f in dataclasses.fields(RunLog):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "path":
            continue
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        elif f.name in ("series", "forces"):
            assert x.keys() == y.keys(), f.name
            for k in x:
                for u, v in zip(x[k], y[k]):
                    np.testing.assert_array_equal(u, v, err_msg=f"{f.name}[{k}]")
        elif f.name == "command":
            for u, v in zip(x, y):
                np.testing.assert_array_equal(u, v)
        elif f.name in ("vo", "sa"):
            assert x.keys() == y.keys(), f.name
            for k in x:
                for g in dataclasses.fields(x[k]):
                    u, v = getattr(x[k], g.name), getattr(y[k], g.name)
                    np.testing.assert_array_equal(u, v, err_msg=f"{f.name}[{k}].{g.name}")
        else:
            assert x == y, f.name


def raw_rows(path: Path) -> dict:
    """(entity, component) -> (steps, instances per row) of every temporal column."""
    from research.log.reader import _open, _Store

    store = _Store()
    for chunk in _open(path)[1]:
        store.add(chunk)
    return {
        key: (steps.tolist(), column.value_lengths().to_pylist())
        for key in sorted((e, c) for e, comps in store._parts.items() for c in comps)
        for steps, column in [store.temporal(*key)]
    }


# 7: the brief's case; 5: both mode switches (k = 15, 30) open a chunk, so the
# previous mode and the clearing rows must carry over chunk boundaries.
@pytest.mark.parametrize("chunk_steps", [7, 5])
def test_small_chunks_read_back_as_one_chunk(tmp_path, scripted, chunk_steps):
    _, _, path, whole = scripted
    ep, frames, chunked = run(tmp_path, chunk_steps=chunk_steps)
    assert len(frames) == 50
    assert_same_log(load_run(chunked), whole)
    # the same rows, the empty rows that clear an entity included
    assert raw_rows(chunked) == raw_rows(path)


def test_a_recorder_refuses_to_start_when_rerun_is_off(tmp_path):
    env = {"RERUN": "off", "PATH": str(Path(sys.executable).parent)}
    code = (
        "from pathlib import Path\n"
        "from tests.log.test_recording import recorder, make_scenario, Scripted\n"
        "recorder(Path('episode.rrd'), make_scenario(), Scripted())\n"
    )
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, env={**env, "PYTHONPATH": str(root)}, capture_output=True, text=True
    )
    assert out.returncode != 0 and "RERUN=off" in out.stderr
    assert list(tmp_path.iterdir()) == []


def test_the_sensor_outline_is_the_sector_of_the_range_and_view_around_the_heading():
    from research.log.writer import ARC_SEGMENTS, sensor_outline

    position = np.array([[1.0, 2.0], [0.0, 0.0]])
    heading = np.array([0.0, np.pi / 2])
    bounds = (-5.0, -5.0, 5.0, 5.0)
    sector = sensor_outline(position, heading, 3.0, np.pi / 2, bounds)
    assert sector.shape == (2, ARC_SEGMENTS + 3, 2)
    # closed at the robot's centre, its arc at the range, within +-fov/2 of the heading
    np.testing.assert_allclose(sector[:, 0], position)
    np.testing.assert_allclose(sector[:, -1], position)
    arc = sector[:, 1:-1] - position[:, None, :]
    np.testing.assert_allclose(np.hypot(arc[..., 0], arc[..., 1]), 3.0)
    bearing = np.arctan2(arc[..., 1], arc[..., 0]) - heading[:, None]
    bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(bearing.min(axis=1), -np.pi / 4, atol=1e-12)
    np.testing.assert_allclose(bearing.max(axis=1), np.pi / 4, atol=1e-12)
    # all round: a circle of the range; unlimited range: rays across the map
    circle = sensor_outline(position, heading, 3.0, 2 * np.pi, bounds)
    np.testing.assert_allclose(np.hypot(*(circle - position[:, None, :]).transpose(2, 0, 1)), 3.0)
    rays = sensor_outline(position, heading, np.inf, np.pi / 2, bounds)
    assert np.hypot(*(rays[0, 1] - position[0])) > np.hypot(10.0, 10.0)
    # nothing to draw for a sensor that sees everything
    assert sensor_outline(position, heading, np.inf, 2 * np.pi, bounds) is None
