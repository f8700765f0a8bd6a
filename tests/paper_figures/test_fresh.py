"""Committed figures that are never stale: ``python -m paper_figures --check
DIR`` redraws every figure and compares its pixels with DIR's copy, the
stamp in each PNG says which code and logs drew it, ``--update DIR``
refreshes the copies."""

from __future__ import annotations

import dataclasses
import hashlib
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageDraw, PngImagePlugin

from paper_figures.freshness import TOLERANCE, compare, explain
from paper_figures.stamp import KEYS, Stamp, log_digest, read_stamp
from research.log.reader import load_run
from tests.conftest import ROOT
from tests.paper_figures.conftest import DRAWN, SKIPPED


def figures(args: list[str]) -> subprocess.CompletedProcess:
    """``python -m paper_figures ARGS``, as a user runs it."""
    return subprocess.run([sys.executable, "-m", "paper_figures", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)


def committed_copies(cli, folder: Path) -> Path:
    """The PNGs the CLI drew, copied as a committed folder would hold them."""
    done, out = cli
    assert done.returncode == 0, done.stdout + done.stderr
    folder.mkdir()
    for png in out.glob("*.png"):
        shutil.copyfile(png, folder / png.name)
    return folder


def contents(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def line_of(stdout: str, name: str) -> str:
    return next(line for line in stdout.splitlines() if line.startswith(f"{name}: "))


def draw_a_line(png: Path) -> None:
    """A diagonal line over the figure, keeping its stamp."""
    with Image.open(png) as image:
        text = dict(image.text)
        image = image.convert("RGBA")
    ImageDraw.Draw(image).line([(0, 0), (image.width - 1, image.height - 1)], fill=(255, 0, 0, 255), width=3)
    info = PngImagePlugin.PngInfo()
    for key, value in text.items():
        info.add_text(key, value)
    image.save(png, pnginfo=info)


# --------------------------------------------------------------------------
# --check and --update, through the command line
# --------------------------------------------------------------------------


def test_check_passes_on_fresh_copies_and_writes_nothing(cli, runs_root, tmp_path):
    folder = committed_copies(cli, tmp_path / "committed")
    before = contents(folder)
    done = figures(["--runs", str(runs_root), "--check", str(folder)])
    assert done.returncode == 0, done.stdout + done.stderr
    for name in DRAWN:
        assert line_of(done.stdout, name) == f"{name}: fresh"
    for name in SKIPPED:  # no paper_5_2 logs: said, and not a failure
        assert line_of(done.stdout, name).startswith(f"{name}: missing log: no readable log under")
    assert contents(folder) == before  # not a byte written, nothing added


def test_check_names_stale_and_missing_copies_and_says_why(cli, runs_root, tmp_path):
    folder = committed_copies(cli, tmp_path / "committed")
    draw_a_line(folder / "fig04_forces.png")
    shutil.copyfile(folder / "fig02_rav.png", folder / "fig01_vo_regions.png")
    (folder / "fig05_gravity_imbalance.png").unlink()
    (folder / "fig07_oscillation.png").write_bytes(b"not a PNG")
    # one log fewer: Fig. 9 and 10 draw both IAPF-SA seeds, nothing else reads them
    runs = tmp_path / "runs"
    shutil.copytree(runs_root, runs)
    shutil.rmtree(runs / "paper_5_1" / "iapf_sa" / "seed_1")
    before = contents(folder)

    done = figures(["--runs", str(runs), "--check", str(folder)])
    assert done.returncode == 1, done.stdout + done.stderr
    # same logs, and (unless a source file changed since the copies were drawn) the same code:
    # only the pixels tell
    lined = line_of(done.stdout, "fig04_forces")
    assert lined.startswith("fig04_forces: stale: ") and "pixels differ" in lined and "other logs" not in lined
    assert line_of(done.stdout, "fig01_vo_regions").startswith("fig01_vo_regions: stale: ")
    assert line_of(done.stdout, "fig05_gravity_imbalance").startswith("fig05_gravity_imbalance: missing: no ")
    for name in ("fig09_trajectories_5_1", "fig10_metrics_5_1"):
        line = line_of(done.stdout, name)
        assert line.startswith(f"{name}: stale: ")
        assert "drawn from other logs (1 gone: paper_5_1/iapf_sa/seed_1); " in line
    assert line_of(done.stdout, "fig07_oscillation").startswith("fig07_oscillation: stale: cannot read ")
    for name in ("fig02_rav", "fig03_tg_mv", "fig06_local_minimum", "gallery_overview"):
        assert line_of(done.stdout, name) == f"{name}: fresh"
    assert "4 fresh, 5 stale, 1 missing, 2 missing log" in done.stdout
    assert f"--update {folder}" in done.stdout
    assert contents(folder) == before


def test_update_refreshes_stale_and_missing_copies_only(cli, runs_root, tmp_path):
    _, fresh = cli
    folder = committed_copies(cli, tmp_path / "committed")
    draw_a_line(folder / "fig04_forces.png")
    draw_a_line(folder / "fig06_local_minimum.png")  # drawn with missing logs: must be kept as it is
    (folder / "fig05_gravity_imbalance.png").unlink()
    lined = (folder / "fig06_local_minimum.png").read_bytes()
    kept = (folder / "fig02_rav.png").stat().st_mtime_ns

    done = figures(["--runs", str(runs_root), "--update", str(folder)])
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"fig04_forces: updated {folder / 'fig04_forces.png'}" in done.stdout
    assert f"fig05_gravity_imbalance: added {folder / 'fig05_gravity_imbalance.png'}" in done.stdout
    assert "fig06_local_minimum: stale, not updated: drawn with missing: local_minimum/apf (no log)" in done.stdout
    assert "fig02_rav: fresh, kept" in done.stdout
    assert (folder / "fig06_local_minimum.png").read_bytes() == lined
    assert (folder / "fig02_rav.png").stat().st_mtime_ns == kept  # a fresh copy is not rewritten
    for name in ("fig04_forces", "fig05_gravity_imbalance"):
        assert compare(fresh / f"{name}.png", folder / f"{name}.png") is None


@pytest.mark.parametrize("args,needle", [
    (["--check", "{tmp}/nowhere"], "is not a folder"),
    (["--update", "{tmp}/nowhere"], "is not a folder"),
    (["--check", "{tmp}", "--runs", "{tmp}/no_runs"], "no runs tree at"),
    (["--check", "{tmp}", "--runs", "{tmp}"], "no log of the figures under"),
    (["--check", "{tmp}", "--out", "{tmp}/out"], "--check and --update compare with DIR"),
])
def test_bad_input_exits_2(tmp_path, capsys, args, needle):
    from paper_figures.__main__ import main

    try:
        code = main([a.format(tmp=tmp_path) for a in args])
    except SystemExit as exited:  # argparse's own refusals
        code = exited.code
    assert code == 2
    assert needle in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------
# the stamp
# --------------------------------------------------------------------------


def git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=True).stdout


def test_each_png_names_its_commit_and_the_logs_it_was_drawn_from(cli, runs_root):
    _, out = cli
    head = git("rev-parse", "HEAD").strip()
    commit = head + ("+dirty" if git("status", "--porcelain").strip() else "")
    expected = {
        # each figure lists what it read, not what its module's other figures read
        "fig04_forces": ["paper_5_1/iapf/seed_0"],
        "fig05_gravity_imbalance": ["gallery/gravity_imbalance/apf", "gallery/gravity_imbalance/iapf"],
        "fig09_trajectories_5_1": ["paper_5_1/iapf/seed_0", "paper_5_1/iapf_mvvo/seed_0",
                                   "paper_5_1/iapf_sa/seed_0", "paper_5_1/iapf_sa/seed_1"],
    }
    for name, runs in expected.items():
        with Image.open(out / f"{name}.png") as image:
            text = dict(image.text)
        assert "Software" not in text  # no version tag beyond the stamp's
        assert text[KEYS["commit"]] == commit
        assert len(text[KEYS["code"]]) == 64
        lines = [f"{log_digest(load_run(runs_root / r / 'episode.rrd'))}  {r}/episode.rrd" for r in runs]
        assert text[KEYS["log_list"]] == "\n".join(lines)
        assert text[KEYS["logs"]] == hashlib.sha256("\n".join(lines).encode()).hexdigest()
        stamp = read_stamp(out / f"{name}.png")
        assert stamp.logs_digest == text[KEYS["logs"]] and sorted(stamp.logs) == [f"{r}/episode.rrd" for r in runs]


def test_a_log_digest_is_of_the_data_not_of_where_or_how_the_run_was_written(runs_root):
    run = load_run(runs_root / "paper_5_1" / "iapf" / "seed_0" / "episode.rrd")
    digest = log_digest(run)
    flag = next(line for line in run.config_yaml.splitlines() if line.startswith("overwrite: "))
    flipped = "overwrite: " + ("true" if flag.endswith("false") else "false")
    relaunched = dataclasses.replace(run, path=Path("elsewhere/episode.rrd"), recording_id="another",
                                     config_yaml=run.config_yaml.replace(flag, flipped))
    assert log_digest(relaunched) == digest
    moved = run.positions.copy()
    moved[-1, 0] += 1e-9
    assert log_digest(dataclasses.replace(run, positions=moved)) != digest
    other_gain = run.config_yaml.replace("xi: ", "xi: 9", 1)
    assert other_gain != run.config_yaml and log_digest(dataclasses.replace(run, config_yaml=other_gain)) != digest


def stamp(code="c0de", logs=None, matplotlib="3.11.2", commit="abc+dirty") -> Stamp:
    return Stamp(commit, code, {"a/episode.rrd": "1", "b/episode.rrd": "2"} if logs is None else logs, matplotlib)


def test_the_explanation_tells_other_code_from_other_logs():
    now = stamp(commit="def")
    assert explain(stamp(code="old"), now) == "drawn by other code (committed copy: commit abc+dirty, now def)"
    assert explain(stamp(logs={"a/episode.rrd": "0", "c/episode.rrd": "3"}), now) == (
        "drawn from other logs (1 changed: a; 1 new: b; 1 gone: c)")
    both = explain(stamp(code="old", logs={}), now)
    assert both.startswith("drawn by other code") and "drawn from other logs (2 new: a, b)" in both
    # another commit of the same code is not other code
    assert explain(stamp(matplotlib="3.8.0"), now) == "same code and logs, drawn by matplotlib 3.8.0, now 3.11.2"
    assert explain(None, now) == "the committed copy has no stamp"


# --------------------------------------------------------------------------
# the pixel comparison
# --------------------------------------------------------------------------


def png(path: Path, pixels: np.ndarray) -> Path:
    Image.fromarray(pixels.astype(np.uint8), "RGBA").save(path)
    return path


def test_pixels_decide_within_the_antialiasing_tolerance(tmp_path):
    base = np.full((40, 60, 4), 255)
    a = png(tmp_path / "a.png", base)
    noise = base.copy()
    noise[10:20, 5:9, :3] -= TOLERANCE  # as far as rounding in an edge goes
    assert compare(a, png(tmp_path / "noise.png", noise)) is None
    mark = base.copy()
    mark[12, 7, 0] -= TOLERANCE + 1
    mark[30, 50, 1] = 0
    difference = compare(a, png(tmp_path / "mark.png", mark))
    assert (difference.pixels, difference.total, difference.box) == (2, 2400, (7, 50, 12, 30))
    assert str(difference) == "2 pixels differ (0.083 %) in x 7..50, y 12..30"
    wider = compare(a, png(tmp_path / "wider.png", np.full((40, 61, 4), 255)))
    assert str(wider) == "size 61x40 px, committed 60x40 px"
