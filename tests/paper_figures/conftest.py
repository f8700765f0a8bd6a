"""The runs the figure tests draw from, and the figures drawn from them by
the command line: session-scoped fixtures of this conftest, built once per
test process and shared by test_figures.py and test_fresh.py."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from tests.conftest import ROOT, compose_run

# The runs the figures need, laid out like runs/, kept short.
RUNS = {
    "paper_5_1/iapf/seed_0": ["scenario=two_static", "planner=iapf", "seed=0"],
    "paper_5_1/iapf_mvvo/seed_0": ["scenario=two_static", "planner=iapf_mvvo", "seed=0"],
    "paper_5_1/iapf_sa/seed_0": ["scenario=two_static", "planner=iapf_sa", "seed=0", "scenario.max_time=40"],
    "paper_5_1/iapf_sa/seed_1": ["scenario=two_static", "planner=iapf_sa", "seed=1", "scenario.max_time=40"],
    "gallery/gravity_imbalance/apf": ["scenario=gravity_imbalance", "planner=apf"],
    "gallery/gravity_imbalance/iapf": ["scenario=gravity_imbalance", "planner=iapf", "scenario.max_time=20"],
}
DRAWN = (
    "fig01_vo_regions", "fig02_rav", "fig03_tg_mv", "fig04_forces", "fig05_gravity_imbalance",
    "fig06_local_minimum", "fig07_oscillation", "fig09_trajectories_5_1", "fig10_metrics_5_1", "gallery_overview",
)
SKIPPED = ("fig11_trajectories_5_2", "fig12_metrics_5_2")  # no paper_5_2 logs in this tree


@pytest.fixture(scope="session")
def runs_root(tmp_path_factory) -> Path:
    from research.run import run  # the test makes the logs; the figure code never imports this

    root = tmp_path_factory.mktemp("runs")
    for sub, overrides in RUNS.items():
        composed, cfg = compose_run(overrides)
        run(cfg, root / sub, OmegaConf.to_yaml(composed, resolve=True))
    return root


# Runs the CLI in a fresh interpreter and reports which research modules it loaded.
CLI = """
import json, sys
from paper_figures.__main__ import main
rc = main(["--runs", sys.argv[1], "--out", sys.argv[2]])
print("MODULES " + json.dumps(sorted(m for m in sys.modules if m.split(".")[0] == "research")))
sys.exit(rc)
"""


@pytest.fixture(scope="session")
def cli(runs_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("figures")
    done = subprocess.run([sys.executable, "-c", CLI, str(runs_root), str(out)], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    return done, out
