"""``python -m research.diff BEFORE AFTER [--tolerance 1e-9] [--common-keys]``: do
two sweeps hold the same results, run by run?

Every ``metrics.json`` under BEFORE is paired with the one at the same path
under AFTER and compared key by key: strings, integers and booleans exactly,
floats within ``--tolerance`` (absolute or relative, whichever is looser: a
change of floating-point order moves the last bits). Wall-clock keys
(``step_compute_us``) are left out, as no two runs share them, and so is the
run's fingerprint of its files (``log_sha256`` and the rest: rerun's chunk
ids differ between processes), which says the files are whole, not what
they hold. Use it to show
that a refactoring changed no result, or that a sweep reproduces a published
one. The summary counts the runs that agree, and among them those that agree
bit for bit.

A key only one side has is a difference, unless ``--common-keys``: then only
the keys both runs hold are compared, and the keys one side lacks are named
once in the summary. That compares a sweep with one written by an older
version that recorded fewer metrics.

Exit codes: 0 every run agrees, 1 some differ or are missing on one side,
2 bad input (a directory that does not exist or holds no metrics.json).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from research.episode.completeness import FINGERPRINT_KEYS

# Measured on the machine, not computed from config and seed.
WALL_CLOCK_KEYS = frozenset({"step_compute_us"})
LEFT_OUT = WALL_CLOCK_KEYS | frozenset(FINGERPRINT_KEYS)


def find_metrics(root: Path) -> dict[str, Path]:
    """metrics.json files under ``root`` by their run directory relative to it."""
    return {str(p.parent.relative_to(root)): p for p in sorted(root.rglob("metrics.json"))}


def differences(a: Any, b: Any, tolerance: float, where: str = "", one_sided: set[str] | None = None) -> list[str]:
    """Where two JSON values differ, as 'key: a != b' lines (empty: they
    agree). A key only one side has is a line, or, given ``one_sided``, is
    added to it as 'key (only in after)' instead."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for key in sorted(set(a) | set(b)):
            if key in LEFT_OUT:
                continue
            name = f"{where}.{key}" if where else key
            if key not in a or key not in b:
                side = "after" if key not in a else "before"
                if one_sided is None:
                    out.append(f"{name}: only in {side}")
                else:
                    one_sided.add(f"{name} (only in {side})")
            else:
                out.extend(differences(a[key], b[key], tolerance, name, one_sided))
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: {len(a)} items != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b))
                for d in differences(x, y, tolerance, f"{where}[{i}]", one_sided)]
    floats = (float, int)
    if isinstance(a, floats) and isinstance(b, floats) and not isinstance(a, bool) and not isinstance(b, bool):
        if isinstance(a, float) or isinstance(b, float):
            if math.isclose(a, b, rel_tol=tolerance, abs_tol=tolerance) or (math.isnan(a) and math.isnan(b)):
                return []
            return [f"{where}: {a!r} != {b!r}"]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


@dataclass
class Comparison:
    """``report``: per run directory the differences found (missing runs
    included); ``common``: the runs both sides hold; ``exact``: those of
    them that agree bit for bit; ``one_sided``: with common_keys, the keys
    only one side has, over all runs."""

    report: dict[str, list[str]]
    common: int
    exact: int
    one_sided: set[str] = field(default_factory=set)


def compare(before: Path, after: Path, tolerance: float, common_keys: bool = False) -> Comparison:
    """Every run of ``before`` against the one at the same path under ``after``."""
    a, b = find_metrics(before), find_metrics(after)
    result = Comparison({}, len(set(a) & set(b)), 0)
    one_sided = result.one_sided if common_keys else None
    for run in sorted(set(a) | set(b)):
        if run not in b:
            result.report[run] = ["missing after"]
        elif run not in a:
            result.report[run] = ["missing before"]
        else:
            x, y = json.loads(a[run].read_text()), json.loads(b[run].read_text())
            if not differences(x, y, 0.0, one_sided=one_sided):
                result.exact += 1  # bit for bit, so within any tolerance too
                continue
            found = differences(x, y, tolerance, one_sided=one_sided)
            if found:
                result.report[run] = found
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m research.diff", description=__doc__.split("\n\n")[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--tolerance", type=float, default=1e-9, help="for floats, absolute or relative (default 1e-9)")
    parser.add_argument("--common-keys", action="store_true",
                        help="compare only the keys both runs hold, naming the others once (an older version's sweep)")
    args = parser.parse_args(argv)
    for d in (args.before, args.after):
        if not d.is_dir() or not find_metrics(d):
            print(f"error: {d} is not a directory holding metrics.json files", file=sys.stderr)
            return 2
    if not args.tolerance >= 0.0:
        print(f"error: --tolerance must be >= 0, got {args.tolerance}", file=sys.stderr)
        return 2
    result = compare(args.before, args.after, args.tolerance, args.common_keys)
    for run, found in result.report.items():
        print(f"{run}: " + "; ".join(found))
    differ = sum(1 for f in result.report.values() if f not in (["missing after"], ["missing before"]))
    missing = len(result.report) - differ
    if result.one_sided:
        print("compared without the keys one side lacks: " + ", ".join(sorted(result.one_sided)))
    print(f"{result.common} runs in both: {result.common - differ} agree ({result.exact} bit for bit), "
          f"{differ} differ; {missing} on one side only "
          f"(tolerance {args.tolerance:g}; {', '.join(sorted(LEFT_OUT))} left out)")
    return 0 if not result.report else 1


if __name__ == "__main__":
    raise SystemExit(main())
