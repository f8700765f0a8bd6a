"""A planner's own rules in the log (IAPF-MVVO+): every value of
Diagnostics.rules and VODiagnostics.rules at its frame under
series/rules/<name>, absent where it is infinite or undefined, and a panel
per unit in the viewer; the escalation events in the event log."""

from __future__ import annotations

import math

import numpy as np
import pytest

from research.episode.simulate import simulate
from research.log import writer as R
from research.log.reader import load_run
from research.log.writer import Recorder
from research.planners import build_planner
from research.world.scenario import build_scenario
from tests.conftest import Frames, compose_run
from tests.log.test_blueprint import views

pytestmark = pytest.mark.usefixtures("strict_rerun")


class Both:
    """A sink that records the log and keeps every frame."""

    def __init__(self, rec):
        self.rec, self.frames = rec, Frames()

    def record(self, frame):
        self.frames.record(frame)
        self.rec.record(frame)

    def world(self, frame):
        self.rec.world(frame)

    def close(self, episode):
        self.rec.close(episode)


@pytest.fixture(scope="module")
def plus_run(tmp_path_factory):
    _, cfg = compose_run(["scenario=two_static", "planner=iapf_mvvo_plus", "log.chunk_steps=64"])
    sc = build_scenario(cfg.scenario)
    planner = build_planner(cfg.planner, cfg.gains)
    path = tmp_path_factory.mktemp("plus") / "episode.rrd"
    rec = Recorder.for_run(path, scenario=sc, planner=planner, seed=0, dt=cfg.sim.dt, config_yaml="plus",
                           chunk_steps=64)
    sink = Both(rec)
    simulate(sc, planner, cfg.sim, np.random.default_rng(0), sink=sink)
    return path, sink.frames.frames


def test_every_finite_rule_value_is_logged_at_its_step_and_nothing_else(plus_run):
    path, frames = plus_run
    run = load_run(path)
    expected: dict[str, dict[int, float]] = {}
    for f in frames:
        d = getattr(f, "diagnostics", None)
        if d is None:
            continue
        for rules in (d.rules, d.vo.rules if d.vo is not None else {}):
            for name, value in rules.items():
                if math.isfinite(value):
                    expected.setdefault(name, {})[f.step] = value
    assert {"speed", "speed_ttc", "escalation", "dwell", "goal_travel", "cones_left_out"} <= set(expected)
    for name, values in expected.items():
        steps, logged = run.series[f"{R.SERIES_RULES}/{name}"]
        assert steps.tolist() == sorted(values), name
        np.testing.assert_allclose(logged, [values[k] for k in sorted(values)], rtol=0, atol=0, err_msg=name)


def test_the_rules_get_their_panels_and_the_switches_their_events(plus_run):
    path, _ = plus_run
    names = set(views(path))
    assert {title for title, _ in R.RULE_PANELS} <= names
    run = load_run(path)
    assert any("collision_risk" in text or "local_minimum" in text for _, text in run.events)
