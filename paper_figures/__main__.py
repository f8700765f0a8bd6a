"""``python -m paper_figures [--runs runs] [--out runs/figures] [--only MODULE ...]``:
regenerate every figure, PNG and PDF, and say what was written, what a
figure had to leave out, what was skipped, and why."""

from __future__ import annotations

import argparse
import sys
import traceback
import warnings
from pathlib import Path

from paper_figures import (
    fig01_03_velocity_space,
    fig04_forces,
    fig05_07_problems,
    fig09_11_trajectories,
    fig10_12_bars,
    gallery_overview,
    style,
)
from paper_figures.sources import Made, Runs, Skipped

MODULES = {
    m.__name__.rsplit(".", 1)[1]: m
    for m in (fig01_03_velocity_space, fig04_forces, fig05_07_problems, fig09_11_trajectories, fig10_12_bars,
              gallery_overview)
}


def main(argv: list[str] | None = None) -> int:
    """Exit status 0 when every module ran and at least one figure was
    written; 1 otherwise."""
    parser = argparse.ArgumentParser(prog="python -m paper_figures", description=__doc__)
    parser.add_argument("--runs", type=Path, default=Path("runs"), help="the runs/ tree to read (default: runs)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: <runs>/figures)")
    parser.add_argument("--only", nargs="*", default=None, choices=sorted(MODULES), help="modules to run")
    args = parser.parse_args(argv)
    out = args.out if args.out is not None else args.runs / "figures"
    runs = Runs(args.runs)
    written: list[tuple[Made, list[Path]]] = []
    skipped: list[Skipped] = []
    failed: list[tuple[str, str]] = []

    with warnings.catch_warnings():
        # an unreadable log is a warning (sources.Runs.load): say it once, on stderr
        warnings.simplefilter("always")
        warnings.showwarning = lambda message, *a, **k: print(f"warning: {message}", file=sys.stderr)
        for name, module in MODULES.items():
            if args.only and name not in args.only:
                continue
            try:
                results = module.make(runs)
                for result in results:
                    if isinstance(result, Skipped):
                        skipped.append(result)
                    else:
                        written.append((result, style.save(result.fig, out, result.name)))
            except Exception:  # one broken figure must not hide the others
                failed.append((name, traceback.format_exc()))

    for result, paths in written:
        print(f"wrote {', '.join(str(p) for p in paths)}")
        for note in result.notes:
            print(f"    shown as missing / left out: {note}")
    for s in skipped:
        print(f"skipped {s.name}: {s.reason}")
    for name, tb in failed:
        print(f"FAILED {name}:\n{tb}", file=sys.stderr)
    for problem in runs.problems:
        print(f"log problem: {problem}")
    print(f"{len(written)} figures written to {out}, {len(skipped)} skipped, {len(failed)} failed")
    return 1 if failed or not written else 0


if __name__ == "__main__":
    raise SystemExit(main())
