"""The figure scripts (paper_figures/): they draw every figure from .rrd logs
alone, show a missing or unreadable log as a visible note, and never import
a planner or the simulation (checked on the source, and on what a full run
actually loads)."""

from __future__ import annotations

import ast
import json
import shutil
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.image import imread  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from tests.conftest import ROOT  # noqa: E402
from tests.paper_figures.conftest import DRAWN, SKIPPED  # noqa: E402

FIGURES = ROOT / "paper_figures"


def texts(fig) -> str:
    return "\n".join(t.get_text() for t in fig.findobj(Text))


# --------------------------------------------------------------------------
# every figure, through the command line
# --------------------------------------------------------------------------

# Which research modules the CLI loaded (conftest.CLI prints them).
FORBIDDEN_AT_RUNTIME = ("research.planners", "research.episode.simulate", "research.maths", "research.run",
                        "research.world.dynamics", "research.maths.stuck")


def test_every_figure_is_written_as_png_and_pdf(cli):
    done, out = cli
    assert done.returncode == 0, done.stdout + done.stderr
    for name in DRAWN:
        png, pdf = out / f"{name}.png", out / f"{name}.pdf"
        assert png.stat().st_size > 15_000, name  # a figure made only of "missing" notes is ~25 kB
        assert pdf.stat().st_size > 5_000, name
        assert pdf.read_bytes()[:5] == b"%PDF-"
        image = imread(png)
        assert image.shape[0] > 500 and image.shape[1] > 800, (name, image.shape)
        assert float(np.std(image[..., :3])) > 0.02, f"{name} is blank"  # not an empty canvas
        assert f"wrote {png}" in done.stdout


def test_figures_without_any_log_are_skipped_and_say_why(cli):
    done, out = cli
    for name in SKIPPED:
        assert not (out / f"{name}.png").exists()
        assert f"skipped {name}: no readable log under" in done.stdout


def test_a_missing_gallery_scenario_is_drawn_as_a_note_and_reported(cli):
    done, _ = cli
    for scenario in ("local_minimum", "oscillation"):
        for planner in ("apf", "iapf"):
            assert f"missing: {scenario}/{planner} (no log)" in done.stdout


def test_the_figures_load_no_planner_and_no_simulation(cli):
    done, _ = cli
    line = next(l for l in done.stdout.splitlines() if l.startswith("MODULES "))
    loaded = json.loads(line[len("MODULES "):])
    assert "research.log.reader" in loaded
    bad = [m for m in loaded if any(m == f or m.startswith(f + ".") for f in FORBIDDEN_AT_RUNTIME)]
    assert not bad, bad


# --------------------------------------------------------------------------
# a missing and an unreadable planner
# --------------------------------------------------------------------------


@pytest.fixture
def damaged_root(runs_root, tmp_path) -> Path:
    """The 5.1 runs without IAPF-SA, and with IAPF-MVVO's log cut in half."""
    root = tmp_path / "runs"
    shutil.copytree(runs_root / "paper_5_1", root / "paper_5_1")
    shutil.rmtree(root / "paper_5_1" / "iapf_sa")
    log = root / "paper_5_1" / "iapf_mvvo" / "seed_0" / "episode.rrd"
    data = log.read_bytes()
    log.write_bytes(data[: len(data) // 2])
    return root


def test_missing_and_unreadable_planners_are_drawn_as_notes(damaged_root, tmp_path):
    from paper_figures import fig01_03_velocity_space, fig09_11_trajectories, fig10_12_bars, style
    from paper_figures.sources import Made, Runs, Skipped

    runs = Runs(damaged_root)
    with pytest.warns(UserWarning, match=r"unreadable log .*iapf_mvvo.*episode\.rrd"):
        trajectories = fig09_11_trajectories.make(runs)
    bars = fig10_12_bars.make(runs)
    fig9, fig10 = trajectories[0], bars[0]
    assert isinstance(fig9, Made) and isinstance(fig10, Made)
    for made in (fig9, fig10):
        assert "missing: paper_5_1/iapf_sa (no log)" in made.notes
        assert "missing: paper_5_1/iapf_mvvo (unreadable log)" in made.notes
    shown = texts(fig9.fig)
    assert "missing: paper_5_1/iapf_sa (no log)" in shown
    assert "missing: paper_5_1/iapf_mvvo (unreadable log)" in shown
    assert "IAPF: stuck after" in shown  # the planner that is there is still drawn
    assert "no log" in texts(fig10.fig)
    for made in (fig9, fig10):
        for path in style.save(made.fig, tmp_path / "out", made.name):
            assert path.stat().st_size > 10_000
    assert any("iapf_mvvo" in p for p in runs.problems)
    # Fig. 1-3 need exactly that log: skipped, with the reason
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # already reported above, the log is cached
        velocity = fig01_03_velocity_space.make(runs)
    assert all(isinstance(s, Skipped) and "iapf_mvvo (unreadable log)" in s.reason for s in velocity)


# --------------------------------------------------------------------------
# what the figures compute
# --------------------------------------------------------------------------


def polygon_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1))))


def test_clip_polygon_cuts_a_triangle_to_the_box():
    from paper_figures.style import clip_polygon

    # (0,0) (2,0) (0,2) holds the whole unit box (x + y <= 2 there)
    assert polygon_area(clip_polygon(np.array([[0, 0], [2, 0], [0, 2]]), (0, 0, 1, 1))) == pytest.approx(1.0)
    # (0,0) (1,0) (0,1) cut at x = 0.5: the integral of 1 - x over [0, 0.5] = 0.375
    clipped = clip_polygon(np.array([[0, 0], [1, 0], [0, 1]]), (0, 0, 0.5, 1))
    assert polygon_area(clipped) == pytest.approx(0.375)
    assert np.all(clipped[:, 0] <= 0.5 + 1e-12)
    assert len(clip_polygon(np.array([[2, 2], [3, 2], [2, 3]]), (0, 0, 1, 1))) == 0


def test_the_representative_seed_is_the_median_time_to_goal(runs_root):
    from paper_figures.sources import Runs, representative, time_ran

    runs, note = Runs(runs_root).experiment("paper_5_1", "iapf_sa")
    assert note is None and [r.seed for r in runs] == [0, 1]
    times = sorted(time_ran(r) for r in runs)
    assert time_ran(representative(runs)) == times[0]  # the lower median of two


def test_the_tg_stand_in_is_the_fastest_rav_sample_on_the_goal_ray(runs_root):
    from paper_figures.fig01_03_velocity_space import find_step
    from paper_figures.sources import Runs

    step = find_step(Runs(runs_root))
    assert not isinstance(step, str), step
    assert "-> mvvo" in step.event
    rav = step.frame.rav
    tg = step.tg_sample()
    speed = np.linalg.norm(rav, axis=1)
    cos = rav @ step.goal_dir / np.maximum(speed, 1e-12)
    on_ray = cos >= np.cos(np.pi / step.n_headings)
    if on_ray.any():
        assert np.linalg.norm(tg) == pytest.approx(speed[on_ray].max())
    else:
        assert tg is None


# --------------------------------------------------------------------------
# the import rule, on the source
# --------------------------------------------------------------------------

ALLOWED_RESEARCH = {"research.log.reader", "research.log.writer"}


def import_violations(source: str, filename: str = "<source>") -> list[str]:
    """What in a figure module's source breaks the rule: figures read logs
    only, through research.log.reader (research.log.writer for its entity-path
    constants, which are UPPER_CASE), and import nothing dynamically."""
    bad = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "research" and alias.name not in ALLOWED_RESEARCH:
                    bad.append(f"import {alias.name}")
                if alias.name.split(".")[0] in ("importlib", "runpy"):
                    bad.append(f"import {alias.name}")
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            root = node.module.split(".")[0]
            if root in ("importlib", "runpy"):
                bad.append(f"from {node.module} import ...")
            if root != "research":
                continue
            if node.module in ("research", "research.log"):  # from research.log import reader
                names = [f"{node.module}.{a.name}" for a in node.names]
                bad += [f"from {node.module} import {n.rpartition('.')[2]}" for n in names if n not in ALLOWED_RESEARCH]
            elif node.module not in ALLOWED_RESEARCH:
                bad.append(f"from {node.module} import ...")
            elif node.module == "research.log.writer":
                bad += [f"from research.log.writer import {a.name} (not a constant)" for a in node.names
                        if not a.name.isupper()]
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("__import__", "exec",
                                                                                              "eval"):
            bad.append(f"{node.func.id}(...)")
    return bad


def test_the_import_checker_catches_what_it_must():
    for source in ("import research.planners", "from research.episode.simulate import simulate",
                   "from research import velocity_obstacle", "import research.run as r",
                   "from research.planners.apf import APF", "from research.log.writer import Recorder",
                   "import importlib", "__import__('research.episode.simulate')"):
        assert import_violations(source), source
    for source in ("from research.log.reader import load_run", "import research.log.reader as L",
                   "from research.log.writer import COMMAND, FORCES", "from research.log import reader",
                   "from paper_figures import style", "from . import style", "import numpy as np"):
        assert not import_violations(source), source


def test_figure_modules_import_only_the_log_reader():
    modules = sorted(FIGURES.glob("*.py"))
    assert {p.name for p in modules} >= {"__init__.py", "__main__.py", "style.py", "sources.py"}
    assert len(modules) >= 9
    for path in modules:
        assert not import_violations(path.read_text(), str(path)), path.name


def test_every_planner_has_a_colour_and_a_label_of_its_own():
    """A planner without one is drawn in the fallback grey next to APF's and
    named by its config name in the legends."""
    from paper_figures import style
    from research.planners import REGISTRY

    assert sorted(style.PLANNER_COLOUR) == sorted(style.PLANNER_LABEL) == sorted(REGISTRY)
    colours = [c.lower() for c in style.PLANNER_COLOUR.values()]
    assert len(set(colours)) == len(colours) and "#333333" not in colours
    assert len(set(style.PLANNER_LABEL.values())) == len(style.PLANNER_LABEL)
