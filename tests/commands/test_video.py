"""research.video: a run's log -> an mp4 or GIF of the map and velocity space.

One short VO-MV episode on the default scene (3 s, 60 steps, VO at every
step) is simulated once; the sweep tests copy its run directory."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import dataclasses

import imageio_ffmpeg
import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image

from paper_figures import style
from research import video
from research.log.reader import load_run
from tests.conftest import ROOT, interrupt, start_as_in_a_terminal

MAX_TIME = 3.0  # [s] the short episode: 60 steps of 0.05 s
W, H = video.SIZE
ONLY_THE_RUN = shutil.ignore_patterns("*.mp4", "*.gif")  # a copied run without the videos of other tests


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("video") / "run"
    r = subprocess.run([sys.executable, "-m", "research.run", "planner=vo_mv", f"scenario.max_time={MAX_TIME}",
                        f"hydra.run.dir={out}"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return out


@pytest.fixture(scope="module")
def run_log(short_run):
    return load_run(short_run / "episode.rrd")


def expected_frames(run, fps: float, speed: float = 1.0) -> int:
    return math.floor((run.times[-1] - run.times[0]) * fps / speed + 1e-9) + 1


def decode(path) -> tuple[dict, list[np.ndarray]]:
    frames = imageio_ffmpeg.read_frames(str(path))
    meta = next(frames)
    w, h = meta["size"]
    return meta, [np.frombuffer(b, np.uint8).reshape(h, w, 3) for b in frames]


def leftovers(root) -> list[str]:
    """Video files (finished or partial) anywhere under root."""
    return sorted(str(p) for p in root.rglob("*") if p.suffix in (".mp4", ".gif") or ".partial" in p.name
                  and p.suffix != ".rrd")


# --------------------------------------------------------------------------
# which step each frame shows (hand-computed)
# --------------------------------------------------------------------------


def test_real_time_at_the_logs_rate_is_one_step_per_frame():
    times = np.arange(489) * 0.05
    assert np.array_equal(video.frame_steps(times, 20.0), np.arange(489))
    assert np.array_equal(video.frame_steps(times, 10.0), np.arange(0, 489, 2))
    assert np.array_equal(video.frame_steps(times, 20.0, speed=4.0), np.arange(0, 489, 4))


def test_a_frame_never_shows_a_later_step_and_the_last_shows_the_end():
    times = np.arange(489) * 0.05  # 24.4 s
    for fps, speed in ((30.0, 1.0), (7.0, 1.0), (24.0, 0.5), (20.0, 3.0)):
        steps = video.frame_steps(times, fps, speed)
        assert len(steps) == math.floor(24.4 * fps / speed + 1e-9) + 1
        assert np.all(np.diff(steps) >= 0)
        frame_time = np.arange(len(steps)) * speed / fps
        assert np.all(times[steps[:-1]] <= frame_time[:-1] + 1e-9)
        assert np.all(frame_time[:-1] - times[steps[:-1]] < 0.05)  # the latest step, not an earlier one
        assert steps[-1] == 488
    assert np.array_equal(video.frame_steps(times, 30.0)[:4], [0, 0, 1, 2])  # 0, 1/30, 2/30, 3/30 s


def test_rv_is_the_acceleration_disc_inside_the_speed_disc():
    rv = video.rv_outline(np.array([0.45, 0.0]), 0.1, 0.5)
    assert np.all(np.linalg.norm(rv, axis=1) <= 0.5 + 1e-12)
    assert np.all(np.linalg.norm(rv - [0.45, 0.0], axis=1) <= 0.1 + 1e-12)
    assert rv[:, 0].max() == pytest.approx(0.5) and rv[:, 0].min() == pytest.approx(0.35)


# --------------------------------------------------------------------------
# the pictures
# --------------------------------------------------------------------------


def colour_mask(image: np.ndarray, colour: str, tol: int = 12) -> np.ndarray:
    rgb = np.round(np.array(to_rgb(colour)) * 255)
    return np.all(np.abs(image[:, :, :3].astype(int) - rgb) <= tol, axis=2)


def pixel_disc(frames: video.Frames, centre, radius: float) -> np.ndarray:
    """(H, W) bool: the pixels of the map within radius [m] of centre."""
    ax = frames.am
    cx, cy = ax.transData.transform(centre)
    r = ax.transData.transform(np.asarray(centre) + [radius, 0.0])[0] - cx
    yy, xx = np.mgrid[0:H, 0:W]
    return (xx + 0.5 - cx) ** 2 + (H - yy - 0.5 - cy) ** 2 <= r ** 2  # image rows go down, display y up


def test_the_trail_shows_the_path_so_far_and_never_the_future(run_log):
    frames = video.Frames(video.Scene.of(run_log))
    k_end = run_log.n_steps
    k_mid = k_end // 2
    p = run_log.positions
    # a point of the path that the robot's disc covers neither at the start nor at the end
    assert np.linalg.norm(p[k_mid] - p[0]) > 0.45 and np.linalg.norm(p[k_end] - p[k_mid]) > 0.45
    near_mid = pixel_disc(frames, p[k_mid], 0.08)
    trail = style.colour(run_log.planner)
    at = {k: colour_mask(frames.frame(k), trail) & near_mid for k in (0, k_mid // 2, k_end)}
    assert at[0].sum() == 0
    assert at[k_mid // 2].sum() == 0  # half-way to p_mid: not there yet
    assert at[k_end].sum() > 10


def test_vo_steps_fill_the_cones_and_draw_the_rav_and_the_chosen_velocity(run_log):
    frames = video.Frames(video.Scene.of(run_log))
    k = 5
    assert k in run_log.vo and len(run_log.vo[k].cones) > 0
    image = frames.frame(k)
    panel = np.zeros((H, W), bool)
    x0, y0, x1, y1 = frames.av.get_window_extent().extents
    panel[int(H - y1):int(H - y0), int(x0):int(x1)] = True
    x0, y0, x1, y1 = frames.inset.get_window_extent().extents
    panel[int(H - y1) - 2:int(H - y0) + 2, int(x0) - 2:int(x1) + 2] = False  # the zoom: its own test
    assert (colour_mask(image, style.DANGER, 2) & panel).sum() > 5000  # filled, not outlines
    assert (colour_mask(image, video.RV_FILL, 2) & panel).sum() > 150  # RV outside the cones
    assert (colour_mask(image, style.colour(run_log.planner)) & panel).sum() > 30  # the chosen velocity
    inset = np.zeros((H, W), bool)
    inset[int(H - y1) + 2:int(H - y0) - 2, int(x0) + 2:int(x1) - 2] = True
    assert (colour_mask(image, "black", 40) & inset).sum() > 500  # the RAV samples, told apart in the zoom
    assert (colour_mask(image, style.DANGER, 2) & inset).sum() > 1000


def test_the_same_log_gives_the_same_frames_whatever_was_drawn_before(run_log):
    a = video.Frames(video.Scene.of(run_log))
    b = video.Frames(video.Scene.of(run_log))
    first = a.frame(40)
    b.frame(3)
    b.frame(run_log.n_steps)
    assert np.array_equal(b.frame(40), first)
    assert not np.array_equal(b.frame(41), first)


# --------------------------------------------------------------------------
# the command
# --------------------------------------------------------------------------


def test_the_default_mp4_plays_the_episode_in_real_time(short_run, run_log, capsys):
    assert video.main([str(short_run)]) == 0
    out = short_run / "episode.mp4"
    meta, frames = decode(out)
    assert len(frames) == expected_frames(run_log, video.DEFAULT_FPS) == run_log.n_steps + 1
    assert tuple(meta["size"]) == (W, H) and meta["fps"] == video.DEFAULT_FPS
    assert all(f.shape == (H, W, 3) for f in frames)
    # the robot moves: the pictures change over time
    changes = [np.abs(frames[i].astype(int) - frames[i + 10].astype(int)).mean() for i in range(0, 50, 10)]
    assert min(changes) > 0.05
    captured = capsys.readouterr()
    assert f"{len(frames)}/{len(frames)} frames" in captured.err  # the progress bar
    assert "written:" in captured.out
    assert leftovers(short_run) == [str(out)]
    out.unlink()


def test_fps_and_speed_set_the_frame_count(short_run, run_log, tmp_path):
    out = tmp_path / "fast.mp4"
    assert video.main([str(short_run), "--out", str(out), "--fps", "8", "--speed", "2"]) == 0
    _, frames = decode(out)
    assert len(frames) == expected_frames(run_log, 8, 2) == 13


def test_a_gif(short_run, run_log, tmp_path):
    out = tmp_path / "clip.gif"
    assert video.main([str(short_run), "--out", str(out)]) == 0
    with Image.open(out) as gif:
        assert gif.size == (W, H)
        assert gif.n_frames == expected_frames(run_log, video.DEFAULT_GIF_FPS)
        assert gif.info["duration"] == 1000 / video.DEFAULT_GIF_FPS
        gif.seek(0)
        first = np.array(gif.convert("RGB"))
        gif.seek(gif.n_frames - 1)
        last = np.array(gif.convert("RGB"))
    assert np.abs(first.astype(int) - last.astype(int)).mean() > 0.5
    assert leftovers(tmp_path) == [str(out)]


def test_a_sweep_gives_one_video_per_run(short_run, tmp_path):
    sweep = tmp_path / "sweep"
    shutil.copytree(short_run, sweep / "vo_mv" / "seed_0", ignore=ONLY_THE_RUN)
    shutil.copytree(short_run, sweep / "other", ignore=ONLY_THE_RUN)
    assert video.main([str(sweep), "--fps", "4"]) == 0
    assert leftovers(sweep) == [str(sweep / "other" / "episode.mp4"), str(sweep / "vo_mv" / "seed_0" / "episode.mp4")]
    out = tmp_path / "videos"
    assert video.main([str(sweep), "--fps", "4", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["other.mp4", "vo_mv__seed_0.mp4"]
    _, frames = decode(out / "other.mp4")
    assert len(frames) == 13


def bad_log(tmp_path):
    d = tmp_path / "broken"
    d.mkdir()
    (d / "episode.rrd").write_bytes(b"not an rrd file")
    return [str(d)], "unreadable log"


@pytest.mark.parametrize("case", ["no such directory", "no episode.rrd", "unreadable", "suffix", "fps 0",
                                  "fps negative", "speed 0", "file for a sweep"])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(case, short_run, tmp_path, capsys):
    run = str(short_run)
    if case == "no such directory":
        argv, says = [str(tmp_path / "nowhere")], "no such directory"
    elif case == "no episode.rrd":
        (tmp_path / "empty").mkdir()
        argv, says = [str(tmp_path / "empty")], "no episode.rrd"
    elif case == "unreadable":
        argv, says = bad_log(tmp_path)
    elif case == "suffix":
        argv, says = [run, "--out", str(tmp_path / "clip.avi")], "unknown suffix '.avi'"
    elif case == "fps 0":
        argv, says = [run, "--out", str(tmp_path / "a.mp4"), "--fps", "0"], "--fps must be a number > 0"
    elif case == "fps negative":
        argv, says = [run, "--out", str(tmp_path / "a.mp4"), "--fps", "-5"], "--fps must be a number > 0"
    elif case == "speed 0":
        argv, says = [run, "--out", str(tmp_path / "a.mp4"), "--speed", "0"], "--speed must be a number > 0"
    else:
        shutil.copytree(short_run, tmp_path / "sweep" / "a", ignore=ONLY_THE_RUN)
        argv, says = [str(tmp_path / "sweep"), "--out", str(tmp_path / "all.mp4")], "must name a directory"
    assert video.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and says in err and err.count("\n") == 1, err
    assert leftovers(tmp_path) == []


def test_the_module_runs_as_a_command(tmp_path):
    r = subprocess.run([sys.executable, "-m", "research.video", str(tmp_path / "nowhere")], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr == f"error: {tmp_path / 'nowhere'}: no such directory\n"


@pytest.mark.parametrize("stop", [KeyboardInterrupt, RuntimeError])
def test_an_interrupted_or_failed_video_leaves_no_file(stop, short_run, tmp_path, monkeypatch, capsys):
    real = video.render

    def stops_midway(run, steps):
        for i, image in enumerate(real(run, steps)):
            if i == 5:
                raise stop("stopped")
            yield image

    monkeypatch.setattr(video, "render", stops_midway)
    out = tmp_path / "clip.mp4"
    if stop is KeyboardInterrupt:
        assert video.main([str(short_run), "--out", str(out)]) == 130
        assert "interrupted" in capsys.readouterr().err
    else:
        with pytest.raises(RuntimeError):
            video.main([str(short_run), "--out", str(out)])
    assert leftovers(tmp_path) == []


def test_ctrl_c_in_a_terminal_removes_the_partial_video(short_run, tmp_path):
    out = tmp_path / "slow.mp4"
    partial = video.partial_name(out)
    # --speed 0.05: 1201 frames, long enough to be interrupted
    proc = start_as_in_a_terminal([sys.executable, "-m", "research.video", str(short_run), "--out", str(out),
                                   "--speed", "0.05"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    interrupt(proc, lambda: partial.exists() and partial.stat().st_size > 0)
    err = proc.stderr.read().decode()
    assert proc.returncode == 130, err
    assert f"interrupted: {out} not written" in err
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("kind", ["shortest_path", "straight_line"])
def test_the_shortest_path_is_drawn_only_when_there_is_one(kind, run_log):
    path = np.array([[-3.0, -3.0], [-0.7, 1.4], [3.0, 3.0]])
    properties = {**run_log.properties, "optimal_path_kind": kind}
    run = dataclasses.replace(run_log, properties=properties, optimal_path=path)
    frames = video.Frames(video.Scene.of(run))
    near = pixel_disc(frames, path[:2].mean(axis=0), 0.2)
    drawn = (colour_mask(frames.frame(0), "0.55", 10) & near).sum()
    assert (drawn > 10) if kind == "shortest_path" else (drawn == 0)
