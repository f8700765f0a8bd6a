"""The benchmark command runs and prints a well-formed table (timings are
checked by reading it, not asserted here)."""

from research.bench import main


def test_bench_prints_a_row_per_planner(capsys):
    assert main(["--repeats", "1"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ") and "---" not in line]
    header, body = rows[0], rows[1:]
    assert header.startswith("| planner |")
    assert [r.split("|")[1].strip() for r in body] == ["apf", "iapf", "vo_tg", "vo_mv", "iapf_sa", "iapf_mvvo"]
    for r in body:
        cells = [c.strip() for c in r.strip("|").split("|")]
        assert len(cells) == 6 and all(float(c) > 0 for c in cells[1:])
