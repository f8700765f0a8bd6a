"""``python -m research.claims SWEEP_DIR [--hand DIR ...] [--out DIR]``: the
paper's claims of 5.1 and 5.2 as rates over a sweep's layouts.

SWEEP_DIR holds runs of iapf, iapf_sa and iapf_mvvo on the claim families
(``experiment=paper_claims``: symmetric_trap and passing_disc, one layout
per seed); ``--hand`` adds the hand-made sweeps (``experiment=paper_5_1``
and ``paper_5_2``, where the seed varies SA's draw only), evaluated per seed
in the same way and set side by side with the drawn layouts. The claims,
their thresholds and how a layout is counted are
``research.analysis.paper_claims``'.

Per claim and family: the layouts where it holds, the layouts evaluated,
the fraction with its Wilson 95 % interval, the layouts missing a planner's
run (named), and for the ratio claims the median ratio with its bootstrap
95 % interval. Printed as markdown and written to ``claims.md`` and
``claims.csv`` (default ``SWEEP_DIR/claims/``).

Exit status: 2 for bad input (a directory that does not exist, a sweep
without runs of the claim families, two runs of one planner on one layout),
with one line on stderr; 1 when a sweep is not complete (its status lines
say which jobs, as research.aggregate's do: the rates describe the complete
runs only); else 0.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from research.aggregate import Sweep, collect, exit_code, status_lines
from research.analysis.paper_claims import CLAIMS, HAND_MADE, SECTION_OF, ClaimRate, claim_rates, hand_made_rates
from research.episode.metrics import write_text_atomic

DEFAULT_OUT = "claims"
COLUMNS = ("sweep", "section", "family", "claim", "paper", "rule", "holds", "evaluated", "missing", "fraction",
           "wilson_low", "wilson_high", "ratio", "ratio_median", "ratio_low", "ratio_high", "ratio_n",
           "missing_seeds")


class BadInput(Exception):
    """One line for stderr; the command exits 2."""


def absent(sweep: Sweep) -> list[tuple[str, int, str]]:
    """(family, seed, planner) of the sweep's jobs that are not complete,
    where their family, planner and seed are known (the seed from the
    job's ``seed=`` override)."""
    out = []
    for i in sweep.incomplete:
        seeds = [o.split("=", 1)[1] for o in i.overrides if re.fullmatch(r"\+*seed=\d+", o)]
        if i.family is not None and i.planner is not None and seeds:
            out.append((i.family, int(seeds[0]), i.planner))
    return out


@dataclass
class Result:
    """One sweep's claims: the directory as given, the sweep, the rates."""

    root: Path
    sweep: Sweep
    rates: list[ClaimRate]


def evaluate(root: Path, hand_made: bool = False) -> Result:
    """The sweep under ``root`` and its claim rates (only the hand-made
    families when ``hand_made``); BadInput when there is nothing to test."""
    if not Path(root).is_dir():
        raise BadInput(f"{root} is not a directory")
    sweep = collect(Path(root))
    families = HAND_MADE.values() if hand_made else SECTION_OF
    try:
        rates = (hand_made_rates if hand_made else claim_rates)(sweep.runs, absent=absent(sweep))
    except ValueError as err:
        raise BadInput(f"{root}: {err}") from err
    if not rates:
        raise BadInput(f"no runs of the claim families ({', '.join(families)}) under {root}")
    return Result(Path(root), sweep, rates)


def _num(x: float, digits: int = 2) -> str:
    return "–" if math.isnan(x) else f"{x:.{digits}f}"


def _holds(r: ClaimRate) -> str:
    if not r.evaluated:
        return "–"
    return f"{r.holds}/{r.evaluated} ({100 * r.fraction:.0f} %)"


def _interval(low: float, high: float) -> str:
    return "–" if math.isnan(low) else f"[{low:.2f}, {high:.2f}]"


def _ratio(r: ClaimRate) -> str:
    if r.claim.ratio is None:
        return ""
    if not r.ratio_n:
        return "–"
    return f"{_num(r.ratio_median)} {_interval(r.ratio_low, r.ratio_high)} (n={r.ratio_n})"


def _ratio_name(r: ClaimRate) -> str:
    if r.claim.ratio is None:
        return ""
    key, num, den = r.claim.ratio
    return f"{'time' if key == 'time_to_goal' else 'path'} {num} / {den}"


def rates_table(rates: list[ClaimRate]) -> str:
    head = "| family | claim (paper) | tested | holds | 95 % interval | missing | median ratio [95 %] |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rates:
        ratio = f"{_ratio_name(r)}: {_ratio(r)}" if r.claim.ratio else ""
        lines.append(f"| {r.family} | {r.claim.section}: {r.claim.paper} | {r.claim.rule} | {_holds(r)} "
                     f"| {_interval(r.low, r.high)} | {r.missing} | {ratio} |")
    return "\n".join(lines) + "\n"


def _hand_cell(r: ClaimRate | None) -> str:
    if r is None or not r.evaluated:
        return "–"
    if r.holds == r.evaluated:
        return f"yes ({r.holds}/{r.evaluated} seeds)"
    if r.holds == 0:
        return f"no (0/{r.evaluated} seeds)"
    return f"{r.holds}/{r.evaluated} seeds"


def side_by_side(drawn: list[ClaimRate], hand: list[ClaimRate]) -> str:
    """One row per claim: the hand-made layout's per-seed result next to the
    drawn layouts' rate, and the ratios of both."""
    by_section_hand = {(r.claim.section, r.claim.key): r for r in hand}
    head = ("| claim (paper) | tested | hand-made layout | drawn layouts | 95 % interval "
            "| median ratio, hand-made | median ratio, drawn [95 %] |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in drawn:
        h = by_section_hand.get((r.claim.section, r.claim.key))
        hand_ratio = _num(h.ratio_median) if h is not None and h.claim.ratio else ""
        ratio = f"{_ratio_name(r)}: {_ratio(r)}" if r.claim.ratio else ""
        lines.append(f"| {r.claim.section}: {r.claim.paper} | {r.claim.rule} | {_hand_cell(h)} | {_holds(r)} "
                     f"| {_interval(r.low, r.high)} | {hand_ratio} | {ratio} |")
    return "\n".join(lines) + "\n"


def _missing_lines(rates: list[ClaimRate]) -> list[str]:
    lines = []
    for r in rates:
        if r.missing:
            lines.append(f"- {r.family}, {r.claim.key}: {r.missing} layout(s) not evaluated, a run of "
                         f"{' or '.join(r.claim.planners)} missing: seed(s) {', '.join(map(str, r.missing_seeds))}")
    return lines


def to_markdown(results: list[Result]) -> str:
    """Each sweep's table with its missing layouts and status lines, then,
    with hand-made sweeps, the side-by-side table."""
    parts = []
    for res in results:
        parts += [f"## {res.root}", "", rates_table(res.rates)]
        missing = _missing_lines(res.rates)
        parts += (["Layouts not evaluated:", *missing, ""] if missing else [])
        parts += [f"{res.root}: {status_lines(res.sweep)[0]}", *status_lines(res.sweep)[1:], ""]
    if len(results) > 1:
        drawn = [r for r in results[0].rates if r.family not in HAND_MADE.values()]
        hand = [r for res in results[1:] for r in res.rates]
        if drawn:
            parts += ["## Hand-made against drawn layouts", "", side_by_side(drawn, hand)]
    return "\n".join(parts).rstrip("\n") + "\n"


def to_csv(results: list[Result]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()

    def cell(x):
        return "" if isinstance(x, float) and math.isnan(x) else x

    for res in results:
        for r in res.rates:
            writer.writerow({k: cell(v) for k, v in {
                "sweep": str(res.root), "section": r.claim.section, "family": r.family, "claim": r.claim.key,
                "paper": r.claim.paper, "rule": r.claim.rule, "holds": r.holds, "evaluated": r.evaluated,
                "missing": r.missing, "fraction": r.fraction, "wilson_low": r.low, "wilson_high": r.high,
                "ratio": _ratio_name(r), "ratio_median": r.ratio_median, "ratio_low": r.ratio_low,
                "ratio_high": r.ratio_high, "ratio_n": r.ratio_n,
                "missing_seeds": " ".join(map(str, r.missing_seeds)),
            }.items()})
    return out.getvalue()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m research.claims", description=__doc__.split("\n\n")[0])
    parser.add_argument("root", type=Path, help="a sweep of the claim families, e.g. runs/paper_claims")
    parser.add_argument("--hand", type=Path, nargs="+", default=[], metavar="DIR",
                        help="hand-made sweeps, e.g. runs/paper_5_1 runs/paper_5_2")
    parser.add_argument("--out", type=Path, default=None, help="output directory (default ROOT/claims)")
    args = parser.parse_args(argv)
    try:
        results = [evaluate(args.root)] + [evaluate(d, hand_made=True) for d in args.hand]
    except BadInput as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    out = args.out if args.out is not None else args.root / DEFAULT_OUT
    out.mkdir(parents=True, exist_ok=True)
    text = to_markdown(results)
    write_text_atomic(out / "claims.md", text)
    write_text_atomic(out / "claims.csv", to_csv(results))
    print(text)
    print(f"written: {out / 'claims.md'}, {out / 'claims.csv'}")
    incomplete = [res for res in results if exit_code(res.sweep)]
    for res in incomplete:
        print(f"error: the sweep under {res.root} is not complete (see above): its claims describe "
              f"{len(res.sweep.runs)} run(s) only", file=sys.stderr)
    return 1 if incomplete else 0


if __name__ == "__main__":
    raise SystemExit(main())
