"""``python -m paper_figures [--runs runs] [--out runs/figures] [--only MODULE ...]``:
regenerate every figure, PNG and PDF, and say what was written, what a
figure had to leave out, what was skipped, and why. Each PNG is stamped
with the code and the logs it was drawn from (paper_figures/stamp.py).

``--check [DIR]`` (DIR: docs/figures) draws every figure into a temporary
folder and compares it, pixel by pixel, with DIR's PNG of the same name:
one line per figure (fresh, stale and why, missing, missing log); exit 1
when a copy is stale or missing, 2 on bad input; DIR is never written.
``--update DIR`` copies the figures that are stale, missing or unstamped
into DIR."""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import traceback
import warnings
from dataclasses import dataclass, field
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
from paper_figures.freshness import Verdict, verdict
from paper_figures.sources import Made, Runs, Skipped, drawn
from paper_figures.stamp import make_stamp, read_stamp

MODULES = {
    m.__name__.rsplit(".", 1)[1]: m
    for m in (fig01_03_velocity_space, fig04_forces, fig05_07_problems, fig09_11_trajectories, fig10_12_bars,
              gallery_overview)
}
COMMITTED = Path("docs/figures")  # the copies docs/results.md shows


@dataclass
class Drawing:
    """What one pass over the modules made: (figure, written paths), the
    figures skipped, the modules that failed (name, traceback)."""

    runs: Runs
    written: list[tuple[Made, list[Path]]] = field(default_factory=list)
    skipped: list[Skipped] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)


def draw(runs: Runs, out: Path, only: list[str] | None = None, formats: tuple[str, ...] = ("png", "pdf")) -> Drawing:
    """Every figure of MODULES (or of only), stamped, into out."""
    done = Drawing(runs)
    with warnings.catch_warnings():
        # an unreadable log is a warning (sources.Runs.load): say it once, on stderr
        warnings.simplefilter("always")
        warnings.showwarning = lambda message, *a, **k: print(f"warning: {message}", file=sys.stderr)
        for name, module in MODULES.items():
            if only and name not in only:
                continue
            try:
                # drawn: a figure function that is not decorated still gets its module's logs
                for result in drawn(module.make)(runs):
                    if isinstance(result, Skipped):
                        done.skipped.append(result)
                    else:
                        stamp = make_stamp(result.logs or {}).png_text()
                        done.written.append((result, style.save(result.fig, out, result.name, stamp=stamp,
                                                                formats=formats)))
            except Exception:  # one broken figure must not hide the others
                done.failed.append((name, traceback.format_exc()))
    return done


def report_failures(done: Drawing) -> None:
    for name, tb in done.failed:
        print(f"FAILED {name}:\n{tb}", file=sys.stderr)
    for problem in done.runs.problems:
        print(f"log problem: {problem}")


def verdicts(done: Drawing, folder: Path, only: list[str] | None) -> list[Verdict]:
    """One verdict per figure drawn or skipped, and per PNG of folder that
    no module drew (when every module ran)."""
    out = [verdict(made.name, folder, paths[0], made.notes) for made, paths in done.written]
    out += [Verdict(s.name, "missing log", s.reason + (f" (its copy in {folder} is not checked)"
                                                       if (folder / f"{s.name}.png").is_file() else ""))
            for s in done.skipped]
    if not only and not done.failed:
        named = {v.name for v in out}
        out += [Verdict(p.stem, "not checked", "no module of paper_figures draws it")
                for p in sorted(folder.glob("*.png")) if p.stem not in named]
    return out


def nothing_read(done: Drawing) -> bool:
    """True, after saying so, when no figure read a log: a runs tree without
    the figures' logs is bad input, not a tree of stale figures."""
    if done.failed or any(made.logs for made, _ in done.written):
        return False
    print(f"error: no log of the figures under {done.runs.root}", file=sys.stderr)
    return True


def check(runs: Runs, folder: Path, only: list[str] | None) -> int:
    with tempfile.TemporaryDirectory(prefix="paper_figures_check_") as tmp:
        done = draw(runs, Path(tmp), only, formats=("png",))
        found = verdicts(done, folder, only)
        for v in found:
            print(v)
    report_failures(done)
    counts = {s: sum(v.status == s for v in found) for s in ("fresh", "stale", "missing", "missing log", "not checked")}
    print(f"{folder}: " + ", ".join(f"{n} {s}" for s, n in counts.items() if n)
          + (f", {len(done.failed)} module(s) failed" if done.failed else ""))
    if nothing_read(done):
        return 2
    if counts["stale"] or counts["missing"]:
        print(f"refresh them: python -m paper_figures --runs {runs.root} --update {folder}")
        return 1
    return 1 if done.failed else 0


def update(runs: Runs, folder: Path, only: list[str] | None) -> int:
    """Copy into folder every figure that is stale, missing or unstamped
    there, but never one drawn with a log missing (its copy is kept)."""
    with tempfile.TemporaryDirectory(prefix="paper_figures_update_") as tmp:
        done = draw(runs, Path(tmp), only, formats=("png",))
        for made, paths in done.written:
            v = verdict(made.name, folder, paths[0], made.notes)
            if v.status == "fresh" and read_stamp(folder / paths[0].name) is not None:
                print(f"{made.name}: fresh, kept")
            elif made.notes:
                print(f"{made.name}: {v.status}, not updated: drawn with {'; '.join(made.notes)}")
            else:
                target = folder / paths[0].name
                partial = target.with_name(target.name + ".partial")
                shutil.copyfile(paths[0], partial)
                partial.replace(target)
                action = {"missing": "added", "fresh": "stamped"}.get(v.status, "updated")
                print(f"{made.name}: {action} {target}")
        for s in done.skipped:
            print(f"{s.name}: missing log, kept: {s.reason}")
    report_failures(done)
    if nothing_read(done):
        return 2
    return 1 if done.failed else 0


def main(argv: list[str] | None = None) -> int:
    """Drawing: exit status 0 when every module ran and at least one figure
    was written; 1 otherwise. --check and --update: see the module's doc."""
    parser = argparse.ArgumentParser(prog="python -m paper_figures", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=Path, default=Path("runs"), help="the runs/ tree to read (default: runs)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: <runs>/figures)")
    parser.add_argument("--only", nargs="*", default=None, choices=sorted(MODULES), help="modules to run")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--check", type=Path, nargs="?", const=COMMITTED, default=None, metavar="DIR",
                      help=f"compare the figures with DIR's PNGs (default: {COMMITTED}); writes nothing")
    mode.add_argument("--update", type=Path, default=None, metavar="DIR",
                      help="copy the stale, missing and unstamped figures into DIR")
    args = parser.parse_args(argv)
    folder = args.check if args.check is not None else args.update
    if folder is not None:
        if args.out is not None:
            parser.error("--out draws; --check and --update compare with DIR")  # exit 2
        if not folder.is_dir():
            print(f"error: {folder} is not a folder", file=sys.stderr)
            return 2
        if not args.runs.is_dir():
            print(f"error: no runs tree at {args.runs}", file=sys.stderr)
            return 2
        return (check if args.check is not None else update)(Runs(args.runs), folder, args.only)

    out = args.out if args.out is not None else args.runs / "figures"
    done = draw(Runs(args.runs), out, args.only)
    for result, paths in done.written:
        print(f"wrote {', '.join(str(p) for p in paths)}")
        for note in result.notes:
            print(f"    shown as missing / left out: {note}")
    for s in done.skipped:
        print(f"skipped {s.name}: {s.reason}")
    report_failures(done)
    print(f"{len(done.written)} figures written to {out}, {len(done.skipped)} skipped, {len(done.failed)} failed")
    return 1 if done.failed or not done.written else 0


if __name__ == "__main__":
    raise SystemExit(main())
