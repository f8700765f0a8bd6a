"""``python -m research.summary DIR``: outcome counts per planner and
scenario (families pooled over seeds) of every run log under DIR, and every
collision with its step and reason. Reads the .rrd logs only
(``research.log.reader.load_runs``); broken or unfinished runs are named, not dropped
silently.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections import Counter, defaultdict
from pathlib import Path

from research.aggregate import family_of
from research.log.reader import load_runs, metrics_from_log
from research.episode.simulate import OUTCOMES


def summarise(root: Path) -> tuple[str, list[str], int]:
    """The markdown table, the collision lines and the number of runs."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        runs = load_runs(root)
    counts: dict[tuple[str, str], Counter] = defaultdict(Counter)
    collisions = []
    for run in runs:
        m = metrics_from_log(run)
        counts[(family_of(run.scenario), run.planner)][m["outcome"]] += 1
        for step, text in run.collisions:
            collisions.append(f"{run.planner} on {run.scenario} (seed {run.seed}), step {step}: {text}")
    rows = ["| scenario | planner | runs | " + " | ".join(OUTCOMES) + " |", "|---|---|---|" + "---|" * len(OUTCOMES)]
    for (scenario, planner), c in sorted(counts.items()):
        rows.append(f"| {scenario} | {planner} | {sum(c.values())} | " + " | ".join(str(c[o]) for o in OUTCOMES) + " |")
    problems = [f"warning: {w.message}" for w in caught]
    return "\n".join(rows), collisions + problems, len(runs)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m research.summary", description=__doc__)
    parser.add_argument("root", type=Path, help="a sweep directory, e.g. runs/safety")
    args = parser.parse_args(argv)
    if not args.root.is_dir():
        print(f"error: {args.root} is not a directory", file=sys.stderr)
        return 2
    table, lines, n = summarise(args.root)
    print(f"{n} runs under {args.root}\n\n{table}\n")
    print("\n".join(lines) if lines else "no collisions")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
