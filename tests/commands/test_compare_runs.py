"""research.compare: runs of one scene overlaid in one recording
(research.log.overlay), read back with rerun's own reader."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf
from rerun.chunk import RrdReader

from research import compare
from research.log import overlay
from research.log.reader import load_run
from research.run import run
from tests.conftest import compose_run

# static_and_moving has a moving obstacle; a different max_time makes the
# runs end at different steps on the same scene (max_time is no part of it)
SCENE = ["scenario=static_and_moving"]
RUNS = {
    "a_iapf": [*SCENE, "planner=iapf", "scenario.max_time=1.5"],  # 30 steps
    "b_mvvo": [*SCENE, "planner=iapf_mvvo", "scenario.max_time=2"],  # 40 steps
    "c_other": ["scenario=two_static", "planner=iapf", "scenario.max_time=1"],
}


def f32(a) -> np.ndarray:
    """What rerun stores for drawn geometry: float32, read back as float64."""
    return np.asarray(a, dtype=np.float32).astype(np.float64)


pytestmark = pytest.mark.usefixtures("strict_rerun")  # bad data raises instead of warning


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    """A sweep-like directory of three short runs: two planners on one scene
    (ending at different steps), and a run of another scenario."""
    root = tmp_path_factory.mktemp("sweep")
    for name, overrides in RUNS.items():
        dcfg, cfg = compose_run(overrides)
        run(cfg, root / name, OmegaConf.to_yaml(dcfg, resolve=True))
    return root


@pytest.fixture(scope="module")
def written(sweep, tmp_path_factory):
    """The comparison of a_iapf and b_mvvo, and its file's rows per entity."""
    out = tmp_path_factory.mktemp("out") / "cmp.rrd"
    assert compare.main([str(sweep / "a_iapf"), str(sweep / "b_mvvo"), "--out", str(out), "--no-viewer"]) == 0
    logs = {"iapf": load_run(sweep / "a_iapf" / "episode.rrd"), "iapf_mvvo": load_run(sweep / "b_mvvo" / "episode.rrd")}
    return out, logs, rows(out)


def rows(path: Path) -> dict:
    """entity -> component -> (steps, values) sorted by step, and
    entity -> component -> static values, of the file's recording."""
    temporal = defaultdict(lambda: defaultdict(list))
    static = defaultdict(dict)
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        entity = chunk.entity_path.lstrip("/")
        for name in batch.schema.names:
            if name in chunk.timeline_names or name.startswith("rerun.controls"):
                continue
            values = batch.column(name).to_pylist()
            if chunk.is_static:
                static[entity][name] = values[-1]
            else:
                steps = batch.column("step").to_pylist()
                temporal[entity][name] += [(s, v) for s, v in zip(steps, values) if v is not None]
    out = {}
    for entity, components in temporal.items():
        out[entity] = {}
        for name, pairs in components.items():
            pairs.sort(key=lambda p: p[0])
            out[entity][name] = ([s for s, _ in pairs], [v for _, v in pairs])
    return {"temporal": out, "static": dict(static)}


def blueprint_rows(path: Path) -> list[tuple[str, dict]]:
    reader = RrdReader(path)
    (store,) = reader.blueprints()
    return [(c.entity_path, row) for c in reader.stream(store=store) for row in c.to_record_batch().to_pylist()]


def points(values) -> np.ndarray:
    return np.array([p for row in values for p in row], dtype=float).reshape(-1, 2)


# --------------------------------------------------------------------------
# the overlay, read back
# --------------------------------------------------------------------------


def test_each_robot_moves_exactly_as_in_its_own_log(written):
    _, logs, r = written
    assert logs["iapf"].n_steps != logs["iapf_mvvo"].n_steps  # the test needs runs of different lengths
    for name, log in logs.items():
        steps, values = r["temporal"][overlay.robot_path(name)]["Points2D:positions"]
        assert steps == list(range(log.n_steps + 1))
        np.testing.assert_array_equal(points(values), f32(log.positions))
        assert r["static"][overlay.robot_path(name)]["Points2D:radii"] == [pytest.approx(log.robot_radius)]


def test_the_trail_at_step_k_holds_exactly_steps_0_to_k(written):
    out, logs, r = written
    for name, log in logs.items():
        steps, strips = r["temporal"][overlay.trail_path(name)]["LineStrips2D:strips"]
        assert steps == list(range(log.n_steps + 1))  # nothing after the run's end
        for k in (0, 1, log.n_steps // 2, log.n_steps):
            upto = [s for s, row in zip(steps, strips) if s <= k]  # what the map shows at step k
            segments = np.array([row[0] for s, row in zip(steps, strips) if s <= k], float)  # (k+1, 2, 2)
            assert len(upto) == k + 1 and segments.shape == (k + 1, 2, 2)
            # row j is p_{j-1} -> p_j (row 0: p_0 -> p_0): together exactly p_0 .. p_k, joined
            np.testing.assert_array_equal(segments[:, 1], f32(log.positions[: k + 1]))
            np.testing.assert_array_equal(segments[:, 0], f32(log.positions[np.maximum(np.arange(k + 1) - 1, 0)]))
    # the map shows each trail's rows from the start up to the cursor, on both timelines
    ranges = {e: row["VisibleTimeRanges:ranges"] for e, row in blueprint_rows(out) if "VisibleTimeRanges:ranges" in row}
    for name in logs:
        (found,) = [v for e, v in ranges.items() if e.endswith(f"/overrides/{overlay.trail_path(name)}/visualizers")]
        assert {t["timeline"] for t in found} == {"step", "sim_time"}
        assert all(t["range"]["start"] is None for t in found)  # infinite: from the beginning


def test_the_obstacles_are_drawn_once_where_they_are_at_each_step(written):
    _, logs, r = written
    longest = max(logs.values(), key=lambda log: log.n_steps)
    assert np.any(longest.obstacle_velocities != 0)  # the scene has a moving obstacle
    with_points = [e for e, c in r["temporal"].items() if "Points2D:positions" in c]
    assert sorted(with_points) == sorted(["world/obstacles"] + [overlay.robot_path(n) for n in logs])
    steps, values = r["temporal"]["world/obstacles"]["Points2D:positions"]
    assert steps == list(range(longest.n_steps + 1))
    n = longest.obstacle_radii.size
    np.testing.assert_array_equal(points(values).reshape(-1, n, 2), f32(longest.obstacle_positions))
    assert r["static"]["world/obstacles"]["Points2D:radii"] == pytest.approx(list(longest.obstacle_radii))


def test_series_one_line_per_run_over_the_longest_episode(written):
    out, logs, r = written
    for name, log in logs.items():
        speed = np.hypot(*log.velocities.T)
        for quantity, expected in (("distance_to_goal", log.distance_to_goal), ("speed", speed),
                                   ("mode", log.mode_index)):
            steps, values = r["temporal"][overlay.series_path(quantity, name)]["Scalars:scalars"]
            assert steps == list(range(log.n_steps + 1))
            np.testing.assert_array_equal(np.concatenate(values), expected)  # float64, exact
        lines = r["static"][overlay.series_path("distance_to_goal", name)]
        assert lines["SeriesLines:names"] == [compare.label(name)]
        rgba = lines["SeriesLines:colors"][0]  # 0xRRGGBBAA
        assert (rgba >> 24, (rgba >> 16) & 255, (rgba >> 8) & 255) == compare.rgb(compare.colour(name))
    end_ns = round(max(float(log.times[-1]) for log in logs.values()) * 1e9)
    axes = [row["TimeAxis:view_range"][0] for _, row in blueprint_rows(out) if "TimeAxis:view_range" in row]
    assert len(axes) == 3 and all(a == {"start": 0, "end": end_ns} for a in axes)


def test_each_outcome_is_a_text_entry_at_the_runs_last_step(written):
    _, logs, r = written
    for name, log in logs.items():
        steps, texts = r["temporal"][overlay.outcome_path(name)]["TextLog:text"]
        assert steps == [log.n_steps]
        assert texts[0][0].startswith(f"{compare.label(name)}: {log.outcome} after ")


def test_robot_labels_name_the_planner_and_its_outcome_at_the_end(written):
    _, logs, r = written
    longest = max(log.n_steps for log in logs.values())
    for name, log in logs.items():
        steps, labels = r["temporal"][overlay.robot_path(name)]["Points2D:labels"]
        assert steps[-1] <= longest
        # at the start every robot is on the start: one label names them all, on the first run's robot
        if name == "iapf":
            assert labels[0] == [f"{compare.label('iapf')} + {compare.label('iapf_mvvo')}"]
        else:
            assert labels[0] == []


def test_the_blueprint_is_sent_active_under_its_own_application_id(written):
    out, logs, _ = written
    (recording,) = RrdReader(out).recordings()
    app = overlay.application_id_for("static_and_moving", ["iapf", "iapf_mvvo"])
    assert recording.application_id == app == "research_compare-static_and_moving-iapf-iapf_mvvo"
    for log in logs.values():  # not the id of either run's own log
        assert RrdReader(log.path).recordings()[0].application_id != app
    rerun_cli = str(Path(sys.executable).parent / "rerun")
    printed = subprocess.run([rerun_cli, "rrd", "print", str(out)], capture_output=True, text=True, timeout=60).stdout
    activation = [line for line in printed.splitlines() if line.startswith("BlueprintActivationCommand")]
    assert len(activation) == 1 and f'"{app}"' in activation[0]
    assert "make_active: true" in activation[0]


# --------------------------------------------------------------------------
# the pure parts, by hand
# --------------------------------------------------------------------------


def test_robots_near_each_other_group_through_others():
    # A at 0, B 0.3 from A, C 0.3 from B (0.6 from A), D far; distance 0.4
    p = np.array([[[0.0, 0.0]], [[0.3, 0.0]], [[0.6, 0.0]], [[5.0, 0.0]]])
    assert overlay.together(p, 0.4)[:, 0].tolist() == [0, 0, 0, 3]
    assert overlay.together(p, 0.2)[:, 0].tolist() == [0, 1, 2, 3]


def test_nested_widths_keep_the_narrowest_and_cap_the_widest():
    np.testing.assert_allclose(overlay.nested_widths(2, 7.5, 2.5, 2.0), [4.5, 2.5])
    np.testing.assert_allclose(overlay.nested_widths(6, 7.5, 2.5, 2.0), [7.5, 6.5, 5.5, 4.5, 3.5, 2.5])


def test_scene_differences_name_what_differs(written):
    _, logs, _ = written
    a, b = logs["iapf"], logs["iapf_mvvo"]
    assert overlay.scene_differences(a, b) == []
    moved = a.positions.copy()
    moved[0] += 0.01
    assert overlay.scene_differences(a, dataclasses.replace(b, positions=moved)) == ["start"]
    assert overlay.scene_differences(a, dataclasses.replace(b, goal=b.goal + 1.0)) == ["goal"]
    faster = b.obstacle_velocities.copy()
    faster[-1] *= 2.0
    assert overlay.scene_differences(a, dataclasses.replace(b, obstacle_velocities=faster)) == ["obstacles"]
    assert overlay.scene_differences(a, dataclasses.replace(b, dt=2 * b.dt)) == ["time step dt"]


# --------------------------------------------------------------------------
# the command: input, output, the viewer
# --------------------------------------------------------------------------


def test_different_scenes_exit_2_naming_them_and_write_nothing(sweep, tmp_path, capsys):
    out = tmp_path / "out" / "cmp.rrd"
    assert compare.main([str(sweep / "a_iapf"), str(sweep / "c_other"), "--out", str(out), "--no-viewer"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: not the same scene")
    assert "c_other (two_static) differs in start, goal, obstacles" in err
    assert not out.exists() and not (tmp_path / "out").exists()


def test_an_existing_out_file_is_not_overwritten(sweep, tmp_path, capsys):
    out = tmp_path / "taken.rrd"
    out.write_bytes(b"someone else's")
    assert compare.main([str(sweep / "a_iapf"), str(sweep / "b_mvvo"), "--out", str(out), "--no-viewer"]) == 2
    assert "--out" in capsys.readouterr().err and out.read_bytes() == b"someone else's"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken.rrd"]


def test_the_default_name_gets_a_suffix_instead_of_overwriting(sweep, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    args = [str(sweep / "a_iapf"), str(sweep / "b_mvvo"), "--no-viewer"]
    assert compare.main(args) == 0
    first = tmp_path / "runs" / "compare" / "static_and_moving_iapf_vs_iapf_mvvo.rrd"
    before = first.read_bytes()
    assert compare.main(args) == 0
    assert first.read_bytes() == before
    assert sorted(p.name for p in first.parent.iterdir()) == [first.name, "static_and_moving_iapf_vs_iapf_mvvo_2.rrd"]
    assert "written: runs/compare/static_and_moving_iapf_vs_iapf_mvvo_2.rrd" in capsys.readouterr().out


def test_a_sweep_directory_gives_the_runs_of_one_scene(sweep, tmp_path):
    out = tmp_path / "sweep.rrd"
    args = [str(sweep), "--scenario", "static_and_moving", "--seed", "0", "--out", str(out), "--no-viewer"]
    assert compare.main(args) == 0
    runs = rows(out)["temporal"]
    assert sorted(e for e in runs if e.startswith(overlay.RUNS) and e.endswith("/robot")) == [
        overlay.robot_path("iapf"), overlay.robot_path("iapf_mvvo")]


def test_a_sweep_run_without_metrics_is_told_by_its_log(sweep, tmp_path):
    copy = tmp_path / "sweep"
    for name in ("a_iapf", "b_mvvo", "c_other"):
        (copy / name).mkdir(parents=True)
        (copy / name / "episode.rrd").write_bytes((sweep / name / "episode.rrd").read_bytes())
    (copy / "a_iapf" / "metrics.json").write_text((sweep / "a_iapf" / "metrics.json").read_text())
    assert compare.runs_in_sweep(copy, "static_and_moving", 0) == [copy / "a_iapf", copy / "b_mvvo"]
    assert compare.runs_in_sweep(copy, "static_and_moving", 1) == []


def garbage_run(root: Path) -> Path:
    d = root / "garbage"
    d.mkdir()
    (d / "episode.rrd").write_bytes(b"not an rrd file")
    return d


@pytest.mark.parametrize("case,message", [
    ("one", "give at least 2 run directories (got 1)"),
    ("missing", "no such directory"),
    ("no_log", "no episode.rrd in it"),
    ("garbage", "unreadable run log"),
    ("sweep_without_seed", "needs both --scenario NAME and --seed N"),
    ("sweep_no_match", "holds 0 finished run(s) of scenario nowhere seed 0"),
])
def test_bad_input_is_one_line_and_exit_2(sweep, tmp_path, capsys, case, message):
    a = str(sweep / "a_iapf")
    empty = tmp_path / "empty"
    empty.mkdir()
    args = {
        "one": [a],
        "missing": [a, str(tmp_path / "nope")],
        "no_log": [a, str(empty)],
        "garbage": [a, str(garbage_run(tmp_path))],
        "sweep_without_seed": [str(sweep), "--scenario", "static_and_moving"],
        "sweep_no_match": [str(sweep), "--scenario", "nowhere", "--seed", "0"],
    }[case]
    out = tmp_path / "never.rrd"
    assert compare.main([*args, "--out", str(out), "--no-viewer"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and message in err
    assert not out.exists()


def test_a_write_that_fails_leaves_no_file(sweep, tmp_path, monkeypatch, capsys):
    def half_written(path, runs, bounds=None):
        Path(path).write_bytes(b"half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(compare, "write_overlay", half_written)
    out = tmp_path / "x.rrd"
    assert compare.main([str(sweep / "a_iapf"), str(sweep / "b_mvvo"), "--out", str(out), "--no-viewer"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err
    assert list(tmp_path.iterdir()) == []


def test_without_a_display_the_command_to_open_it_is_printed(sweep, tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(compare.sys, "platform", "linux")

    def no_viewer(*args, **kwargs):
        raise AssertionError("no viewer may start without a display")

    monkeypatch.setattr(compare.subprocess, "Popen", no_viewer)
    out = tmp_path / "cmp.rrd"
    assert compare.main([str(sweep / "a_iapf"), str(sweep / "b_mvvo"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"--bind 127.0.0.1 {out}" in printed and "open it with" in printed


def test_with_a_display_the_viewer_next_to_python_opens_it_on_localhost(sweep, tmp_path, monkeypatch):
    monkeypatch.setenv("DISPLAY", ":0")
    started = []

    class Viewer:
        def __init__(self, cmd, **kwargs):
            started.append((cmd, kwargs))

    monkeypatch.setattr(compare.subprocess, "Popen", Viewer)
    out = tmp_path / "cmp.rrd"
    assert compare.main([str(sweep / "a_iapf"), str(sweep / "b_mvvo"), "--out", str(out)]) == 0
    ((cmd, kwargs),) = started
    assert cmd == [str(Path(sys.executable).parent / "rerun"), "--bind", "127.0.0.1", str(out)]
    assert kwargs["start_new_session"] is True
    assert os.path.exists(cmd[0])
