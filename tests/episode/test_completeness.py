"""The file checks of research.episode.completeness, on hand-made run
directories: each link of the fingerprint chain, broken alone, is caught."""

import json

import pytest

from research.episode.completeness import COMPLETE, INCOMPLETE, check_files, fingerprint
from research.episode.metrics import LATER_KEYS, METRIC_KEYS

CONFIG = "planner:\n  name: iapf\nseed: 3\n"


def make_run(d, log=b"rrd bytes " * 100):
    d.mkdir(parents=True)
    (d / "episode.rrd").write_bytes(log)
    (d / "config.yaml").write_text(CONFIG)
    m = {k: None for k in METRIC_KEYS} | {"planner": "iapf", "scenario": "two_static", "seed": 3, "steps": 10}
    (d / "metrics.json").write_text(json.dumps(m | fingerprint(d / "episode.rrd", CONFIG, m)))
    job = {"num": 4, "overrides": ["planner=iapf", "seed=3"], "config_sha256": fingerprint(None, CONFIG, m)["config_sha256"]}
    (d / "job.json").write_text(json.dumps(job))
    return d


def edit_json(path, **changes):
    path.write_text(json.dumps(json.loads(path.read_text()) | changes))


def test_an_intact_run_is_complete_with_or_without_its_plan_entry(tmp_path):
    d = make_run(tmp_path / "r")
    assert check_files(d).status == COMPLETE
    assert check_files(d, planned={"num": 4, "overrides": ["planner=iapf", "seed=3"]}).status == COMPLETE


@pytest.mark.parametrize("breaks,reason", [
    (lambda d: (d / "episode.rrd").write_bytes((d / "episode.rrd").read_bytes()[:-1]), "bytes"),
    (lambda d: (d / "episode.rrd").write_bytes(b"Rrd bytes " * 100), "SHA-256"),
    (lambda d: (d / "episode.rrd").unlink(), "missing"),
    (lambda d: (d / "config.yaml").write_text(CONFIG.replace("3", "4")), "config.yaml is not the one"),
    (lambda d: (d / "config.yaml").unlink(), "unreadable config.yaml"),
    (lambda d: edit_json(d / "metrics.json", steps=11), "changed after the run wrote it"),
    (lambda d: (d / "metrics.json").write_text("{"), "unreadable metrics.json"),
    (lambda d: (d / "metrics.json").unlink(), "beside a finished episode.rrd"),
    (lambda d: edit_json(d / "job.json", config_sha256="0" * 64), "not the config of the job"),
    (lambda d: edit_json(d / "job.json", overrides=["planner=iapf", "seed=5"]), "seed=5 (config.yaml has 3)"),
], ids=["truncated", "flipped", "no log", "other config", "no config", "edited metrics", "broken metrics",
        "no metrics", "other job's config", "other job's overrides"])
def test_each_broken_link_makes_the_run_incomplete(tmp_path, breaks, reason):
    d = make_run(tmp_path / "r")
    breaks(d)
    status = check_files(d)
    assert status.status == INCOMPLETE and reason in status.reason


def test_a_run_written_before_the_standard_metrics_is_complete_but_one_without_a_core_key_is_not(tmp_path):
    """An older version's metrics.json lacks spl and the rest: whole, by its
    fingerprint, and complete; one without its outcome is not."""
    for name, drop in (("older", LATER_KEYS), ("broken", ("outcome",))):
        d = tmp_path / name
        d.mkdir()
        (d / "episode.rrd").write_bytes(b"rrd bytes " * 100)
        (d / "config.yaml").write_text(CONFIG)
        m = {k: None for k in METRIC_KEYS if k not in drop} | {"planner": "iapf", "scenario": "two_static",
                                                               "seed": 3, "steps": 10}
        (d / "metrics.json").write_text(json.dumps(m | fingerprint(d / "episode.rrd", CONFIG, m)))
        status = check_files(d)
        if name == "older":
            assert status.status == COMPLETE
        else:
            assert status.status == INCOMPLETE and "lacks outcome" in status.reason


def test_a_directory_holding_another_planned_job_is_incomplete(tmp_path):
    d = make_run(tmp_path / "r")
    status = check_files(d, planned={"num": 5, "overrides": ["planner=iapf", "seed=3"]})
    assert status.status == INCOMPLETE and "holds job #4" in status.reason
