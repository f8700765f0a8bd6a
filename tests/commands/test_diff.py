"""research.diff: two sweeps' metrics.json compared run by run."""

import json

from research.diff import compare, main


def write(root, run, **metrics):
    d = root / run
    d.mkdir(parents=True)
    (d / "metrics.json").write_text(json.dumps({"planner": "iapf", "steps": 10, "step_compute_us": 5.0, **metrics}))


def test_equal_runs_agree_and_wall_clock_is_left_out(tmp_path, capsys):
    write(tmp_path / "a", "iapf/seed_0", path_length=1.0, time_in_mode={"iapf": 2.0})
    write(tmp_path / "b", "iapf/seed_0", path_length=1.0 + 1e-12, time_in_mode={"iapf": 2.0}, step_compute_us=9.0)
    assert main([str(tmp_path / "a"), str(tmp_path / "b")]) == 0
    assert "1 runs in both: 1 agree, 0 differ" in capsys.readouterr().out


def test_a_changed_value_a_missing_run_and_a_changed_outcome_are_named(tmp_path, capsys):
    write(tmp_path / "a", "iapf/seed_0", path_length=1.0, outcome="reached", time_in_mode={"iapf": 2.0})
    write(tmp_path / "a", "iapf/seed_1", path_length=1.0)
    write(tmp_path / "b", "iapf/seed_0", path_length=1.0 + 1e-6, outcome="stuck", time_in_mode={"iapf": 2.5})
    report, common = compare(tmp_path / "a", tmp_path / "b", 1e-9)
    assert common == 1
    assert report["iapf/seed_1"] == ["missing after"]
    found = report["iapf/seed_0"]
    assert any(f.startswith("path_length:") for f in found)
    assert "outcome: 'reached' != 'stuck'" in found
    assert any(f.startswith("time_in_mode.iapf:") for f in found)
    assert main([str(tmp_path / "a"), str(tmp_path / "b")]) == 1
    # a looser tolerance accepts the float, never the outcome
    report, _ = compare(tmp_path / "a", tmp_path / "b", 1.0)
    assert report["iapf/seed_0"] == ["outcome: 'reached' != 'stuck'"]


def test_integers_compare_exactly_and_bad_input_exits_2(tmp_path, capsys):
    write(tmp_path / "a", "r", steps=10)
    write(tmp_path / "b", "r", steps=11)
    report, _ = compare(tmp_path / "a", tmp_path / "b", 0.5)
    assert report["r"] == ["steps: 10 != 11"]
    assert main([str(tmp_path / "a"), str(tmp_path / "nothing")]) == 2
    assert "nothing is not a directory holding metrics.json" in capsys.readouterr().err
