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
    # within the tolerance, not bit for bit
    assert "1 runs in both: 1 agree (0 bit for bit), 0 differ" in capsys.readouterr().out
    assert main([str(tmp_path / "a"), str(tmp_path / "a")]) == 0
    assert "1 runs in both: 1 agree (1 bit for bit), 0 differ" in capsys.readouterr().out


def test_a_changed_value_a_missing_run_and_a_changed_outcome_are_named(tmp_path, capsys):
    write(tmp_path / "a", "iapf/seed_0", path_length=1.0, outcome="reached", time_in_mode={"iapf": 2.0})
    write(tmp_path / "a", "iapf/seed_1", path_length=1.0)
    write(tmp_path / "b", "iapf/seed_0", path_length=1.0 + 1e-6, outcome="stuck", time_in_mode={"iapf": 2.5})
    result = compare(tmp_path / "a", tmp_path / "b", 1e-9)
    report = result.report
    assert result.common == 1 and result.exact == 0
    assert report["iapf/seed_1"] == ["missing after"]
    found = report["iapf/seed_0"]
    assert any(f.startswith("path_length:") for f in found)
    assert "outcome: 'reached' != 'stuck'" in found
    assert any(f.startswith("time_in_mode.iapf:") for f in found)
    assert main([str(tmp_path / "a"), str(tmp_path / "b")]) == 1
    # a looser tolerance accepts the float, never the outcome
    report = compare(tmp_path / "a", tmp_path / "b", 1.0).report
    assert report["iapf/seed_0"] == ["outcome: 'reached' != 'stuck'"]


def test_integers_compare_exactly_and_bad_input_exits_2(tmp_path, capsys):
    write(tmp_path / "a", "r", steps=10)
    write(tmp_path / "b", "r", steps=11)
    report = compare(tmp_path / "a", tmp_path / "b", 0.5).report
    assert report["r"] == ["steps: 10 != 11"]
    assert main([str(tmp_path / "a"), str(tmp_path / "nothing")]) == 2
    assert "nothing is not a directory holding metrics.json" in capsys.readouterr().err


def test_keys_one_side_lacks_differ_unless_common_keys(tmp_path, capsys):
    """An older version's sweep recorded fewer metrics: by default each run
    differs by the keys it lacks; with --common-keys the keys both hold are
    compared (a changed one still differs) and the others named once."""
    for seed in (0, 1):
        write(tmp_path / "a", f"iapf/seed_{seed}", path_length=1.0, time_in_mode={"iapf": 2.0})
        write(tmp_path / "b", f"iapf/seed_{seed}", path_length=1.0, spl=0.9, time_in_mode={"iapf": 2.0, "mvvo": 0.0})
    assert compare(tmp_path / "a", tmp_path / "b", 1e-9).report["iapf/seed_0"] == [
        "spl: only in after", "time_in_mode.mvvo: only in after"]
    assert main([str(tmp_path / "a"), str(tmp_path / "b")]) == 1
    capsys.readouterr()
    result = compare(tmp_path / "a", tmp_path / "b", 1e-9, common_keys=True)
    assert result.report == {} and result.exact == 2
    assert result.one_sided == {"spl (only in after)", "time_in_mode.mvvo (only in after)"}
    assert main([str(tmp_path / "a"), str(tmp_path / "b"), "--common-keys"]) == 0
    out = capsys.readouterr().out
    assert out.count("spl (only in after)") == 1
    assert "2 runs in both: 2 agree (2 bit for bit), 0 differ" in out
    # a key both hold that changed still differs
    write(tmp_path / "b", "iapf/seed_2", path_length=1.5)
    write(tmp_path / "a", "iapf/seed_2", path_length=1.0, sct=0.5)
    result = compare(tmp_path / "a", tmp_path / "b", 1e-9, common_keys=True)
    assert result.report == {"iapf/seed_2": ["path_length: 1.0 != 1.5"]}
    assert "sct (only in before)" in result.one_sided
