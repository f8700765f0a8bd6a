"""The paper's claims of sections 5.1 and 5.2, tested layout by layout.

The paper states its results on one layout each (section 5): in 5.1 "with
the simple IAPF, the robot gets stuck"; IAPF-SA and IAPF-MVVO reach the
goal, the latter "in about one-third of the time" on "a much shorter path",
approaching "the given obstacle the closest"; in 5.2 IAPF reaches the goal
but "slows down so much ... that both the IAPF-SA and IAPF-MVVO algorithms
classify it as stuck", "the IAPF-SA trajectory was the longest, and
therefore, it reached the goal the slowest", and "the simple IAPF and
IAPF-MVVO performed similarly".

Here each claim is a predicate over one layout's episodes: the metrics.json
dicts (``research.episode.metrics``) of iapf, iapf_sa and iapf_mvvo on the
same family and seed, as ``{planner: metrics}``. A layout is a (family,
seed): for a procedural family the seed draws the layout (and SA's walk);
for a hand-made scenario the layout is fixed and the seed varies SA's draw
only. Over many layouts a claim is a rate: the layouts where it holds, the
layouts evaluated, the fraction and its Wilson 95 % interval
(``research.analysis.stats.wilson``).

A claim is evaluated on a layout only when every planner it names has a
complete run there; the layouts where one is missing are counted in
``missing`` and named, never dropped silently. A claim that compares times
or path lengths needs the planners it compares to have reached the goal (the
paper compares runs that did): on a layout where one did not, it does not
hold. The ratio claims also report the median ratio over the layouts where
both reached, with its percentile bootstrap interval
(``research.analysis.stats.bootstrap_median``, seeded by BOOTSTRAP_SEED and
the family and claim, so that a table is reproduced exactly).

Which family tests which section: SECTION_OF. The drawn families are
``research.world.families``' symmetric_trap (5.1) and passing_disc (5.2);
the hand-made ones are conf/scenario/two_static.yaml and
static_and_moving.yaml. (The module is paper_claims, not claims: the command
is research/claims.py, and no two files of the package share a name.)
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from typing import Callable, Iterable, Mapping, Optional

import numpy as np

from research.analysis.episodes import family_of
from research.analysis.stats import bootstrap_median, wilson

PLANNERS = ("iapf", "iapf_sa", "iapf_mvvo")
# The escape mode of each hybrid, as its metrics' time_in_mode names it.
ESCAPE_MODE = {"iapf_sa": "sa", "iapf_mvvo": "mvvo"}
DRAWN = {"5.1": "symmetric_trap", "5.2": "passing_disc"}
HAND_MADE = {"5.1": "two_static", "5.2": "static_and_moving"}
SECTION_OF = {family: section for table in (DRAWN, HAND_MADE) for section, family in table.items()}

# "In about one-third of the time": a time ratio IAPF-MVVO / IAPF-SA of at
# most 1/2, the midpoint between one third and two thirds; a larger ratio is
# nearer "two-thirds" than "one-third". No lower bound: a ratio below a third
# only strengthens what the paper draws from it (the better solution).
THIRD_OF_THE_TIME = 0.5
# "A much shorter path": at most half as long as IAPF-SA's (a factor of two
# is "much"; the hand-made layout gives 0.36).
MUCH_SHORTER = 0.5
# "Performed similarly": within 10 % of each other, the difference a reader
# of the paper's bar charts (Fig. 12) would not tell apart; IAPF-SA differs
# from both by a factor of two in the hand-made layout.
SIMILAR = 0.10
BOOTSTRAP_SEED = 0


def _reached(*runs: dict) -> bool:
    return all(bool(m["reached"]) for m in runs)


def _ratio(a: dict, b: dict, key: str) -> Optional[float]:
    """a[key] / b[key] when both reached the goal, else None."""
    if not _reached(a, b) or not b[key]:
        return None
    return float(a[key]) / float(b[key])


def _escaped(m: dict) -> bool:
    """The hybrid spent time in its escape mode (SA or MVVO)."""
    return float((m.get("time_in_mode") or {}).get(ESCAPE_MODE[m["planner"]], 0.0)) > 0.0


def iapf_is_stuck(r: Mapping[str, dict]) -> bool:
    return r["iapf"]["outcome"] == "stuck"


def sa_reaches(r: Mapping[str, dict]) -> bool:
    return _reached(r["iapf_sa"])


def mvvo_reaches(r: Mapping[str, dict]) -> bool:
    return _reached(r["iapf_mvvo"])


def mvvo_time_a_third_of_sa(r: Mapping[str, dict]) -> bool:
    q = _ratio(r["iapf_mvvo"], r["iapf_sa"], "time_to_goal")
    return q is not None and q <= THIRD_OF_THE_TIME


def mvvo_path_much_shorter_than_sa(r: Mapping[str, dict]) -> bool:
    q = _ratio(r["iapf_mvvo"], r["iapf_sa"], "path_length")
    return q is not None and q <= MUCH_SHORTER


def mvvo_comes_closest(r: Mapping[str, dict]) -> bool:
    closest = r["iapf_mvvo"]["min_clearance"]
    others = [r[p]["min_clearance"] for p in ("iapf", "iapf_sa")]
    return closest is not None and all(c is None or closest < c for c in others)


def iapf_reaches(r: Mapping[str, dict]) -> bool:
    return _reached(r["iapf"])


def both_hybrids_switch_where_iapf_is_not_trapped(r: Mapping[str, dict]) -> bool:
    return _reached(r["iapf"]) and _escaped(r["iapf_sa"]) and _escaped(r["iapf_mvvo"])


def sa_path_longest(r: Mapping[str, dict]) -> bool:
    sa, iapf, mvvo = r["iapf_sa"], r["iapf"], r["iapf_mvvo"]
    return _reached(sa, iapf, mvvo) and sa["path_length"] > max(iapf["path_length"], mvvo["path_length"])


def sa_slowest(r: Mapping[str, dict]) -> bool:
    sa, iapf, mvvo = r["iapf_sa"], r["iapf"], r["iapf_mvvo"]
    return _reached(sa, iapf, mvvo) and sa["time_to_goal"] > max(iapf["time_to_goal"], mvvo["time_to_goal"])


def iapf_and_mvvo_similar_path(r: Mapping[str, dict]) -> bool:
    q = _ratio(r["iapf_mvvo"], r["iapf"], "path_length")
    return q is not None and abs(q - 1.0) <= SIMILAR


def iapf_and_mvvo_similar_time(r: Mapping[str, dict]) -> bool:
    q = _ratio(r["iapf_mvvo"], r["iapf"], "time_to_goal")
    return q is not None and abs(q - 1.0) <= SIMILAR


@dataclass(frozen=True)
class Claim:
    """One claim of the paper: its words, what is tested, the planners whose
    runs it needs, the predicate, and the ratio it reports, if any
    (metric, numerator planner, denominator planner)."""

    key: str
    section: str
    paper: str
    rule: str
    planners: tuple[str, ...]
    holds: Callable[[Mapping[str, dict]], bool]
    ratio: Optional[tuple[str, str, str]] = None


CLAIMS: tuple[Claim, ...] = (
    Claim("iapf_stuck", "5.1", "with the simple IAPF, the robot gets stuck",
          "IAPF's episode ends stuck", ("iapf",), iapf_is_stuck),
    Claim("sa_reaches", "5.1", "IAPF-SA reaches the goal", "IAPF-SA reaches the goal", ("iapf_sa",), sa_reaches),
    Claim("mvvo_reaches", "5.1", "IAPF-MVVO reaches the goal", "IAPF-MVVO reaches the goal",
          ("iapf_mvvo",), mvvo_reaches),
    Claim("mvvo_third_of_sa_time", "5.1", "IAPF-MVVO in about one-third of IAPF-SA's time",
          f"both reach, time IAPF-MVVO / IAPF-SA <= {THIRD_OF_THE_TIME}", ("iapf_sa", "iapf_mvvo"),
          mvvo_time_a_third_of_sa, ("time_to_goal", "iapf_mvvo", "iapf_sa")),
    Claim("mvvo_much_shorter_path", "5.1", "IAPF-MVVO takes a much shorter path",
          f"both reach, path IAPF-MVVO / IAPF-SA <= {MUCH_SHORTER}", ("iapf_sa", "iapf_mvvo"),
          mvvo_path_much_shorter_than_sa, ("path_length", "iapf_mvvo", "iapf_sa")),
    Claim("mvvo_closest", "5.1", "IAPF-MVVO approaches the obstacle the closest",
          "IAPF-MVVO's min clearance below both others'", PLANNERS, mvvo_comes_closest),
    Claim("iapf_reaches", "5.2", "IAPF reaches the goal (no local minimum)", "IAPF reaches the goal",
          ("iapf",), iapf_reaches),
    Claim("hybrids_switch", "5.2", "IAPF slows so much that both hybrids classify it as stuck",
          "IAPF reaches, and IAPF-SA spends time in SA and IAPF-MVVO in MVVO (any trigger: "
          "metrics.json does not record which)", PLANNERS, both_hybrids_switch_where_iapf_is_not_trapped),
    Claim("sa_longest_path", "5.2", "IAPF-SA's trajectory is the longest",
          "all reach, IAPF-SA's path longer than both others'", PLANNERS, sa_path_longest,
          ("path_length", "iapf_sa", "iapf")),
    Claim("sa_slowest", "5.2", "IAPF-SA reaches the goal the slowest",
          "all reach, IAPF-SA's time longer than both others'", PLANNERS, sa_slowest,
          ("time_to_goal", "iapf_sa", "iapf")),
    Claim("similar_path", "5.2", "IAPF and IAPF-MVVO performed similarly: path",
          f"both reach, path IAPF-MVVO / IAPF within 1 +- {SIMILAR}", ("iapf", "iapf_mvvo"),
          iapf_and_mvvo_similar_path, ("path_length", "iapf_mvvo", "iapf")),
    Claim("similar_time", "5.2", "IAPF and IAPF-MVVO performed similarly: time",
          f"both reach, time IAPF-MVVO / IAPF within 1 +- {SIMILAR}", ("iapf", "iapf_mvvo"),
          iapf_and_mvvo_similar_time, ("time_to_goal", "iapf_mvvo", "iapf")),
)


@dataclass(frozen=True)
class ClaimRate:
    """One claim over one family's layouts. fraction = holds / evaluated
    (NaN when none was evaluated), (low, high) its Wilson 95 % interval;
    missing_seeds: the layouts not evaluated for want of a planner's run.
    ratio_*: the median of the claim's ratio over the ratio_n layouts where
    both planners reached, and its bootstrap 95 % interval (NaN without)."""

    claim: Claim
    family: str
    holds: int
    evaluated: int
    missing_seeds: tuple[int, ...]
    low: float
    high: float
    ratio_median: float = math.nan
    ratio_low: float = math.nan
    ratio_high: float = math.nan
    ratio_n: int = 0

    @property
    def fraction(self) -> float:
        return self.holds / self.evaluated if self.evaluated else math.nan

    @property
    def missing(self) -> int:
        return len(self.missing_seeds)


def layouts(runs: Iterable[dict], absent: Iterable[tuple[str, int, str]] = ()
            ) -> dict[tuple[str, int], dict[str, dict]]:
    """(family, seed) -> {planner: metrics} of the claims' planners on the
    families of SECTION_OF. ``absent``: (family, seed, planner) of planned
    runs that are not complete; their layouts appear even when no planner's
    run is there. ValueError when one planner has two runs on one layout (a
    sweep over another key: the claims need one run per planner and layout)."""
    out: dict[tuple[str, int], dict[str, dict]] = defaultdict(dict)
    for m in runs:
        family, planner = family_of(str(m["scenario"])), str(m["planner"])
        if family not in SECTION_OF or planner not in PLANNERS:
            continue
        layout = out[(family, int(m["seed"]))]
        if planner in layout:
            where = [str(x.get("_dir", "?")) for x in (layout[planner], m)]
            raise ValueError(f"two runs of {planner} on {family} seed {m['seed']} ({' and '.join(where)}): "
                             f"the claims compare one run per planner and layout")
        layout[planner] = m
    for family, seed, planner in absent:
        if family in SECTION_OF and planner in PLANNERS:
            out.setdefault((family, int(seed)), {})
    return dict(out)


def rate(claim: Claim, family: str, by_layout: Mapping[tuple[str, int], Mapping[str, dict]]) -> ClaimRate:
    """``claim`` over the layouts of ``family`` in ``by_layout`` (``layouts``)."""
    holds = evaluated = 0
    missing: list[int] = []
    ratios: list[float] = []
    for (fam, seed), runs in sorted(by_layout.items()):
        if fam != family:
            continue
        if any(p not in runs for p in claim.planners):
            missing.append(seed)
            continue
        evaluated += 1
        holds += bool(claim.holds(runs))
        if claim.ratio is not None:
            key, num, den = claim.ratio
            q = _ratio(runs[num], runs[den], key)
            if q is not None:
                ratios.append(q)
    low, high = wilson(holds, evaluated)
    out = ClaimRate(claim, family, holds, evaluated, tuple(missing), low, high)
    if ratios:
        lo, hi = bootstrap_median(ratios, BOOTSTRAP_SEED, family, claim.key)
        out = ClaimRate(claim, family, holds, evaluated, tuple(missing), low, high,
                        float(np.median(ratios)), lo, hi, len(ratios))
    return out


def claim_rates(runs: Iterable[dict], families: Iterable[str] | None = None,
                absent: Iterable[tuple[str, int, str]] = ()) -> list[ClaimRate]:
    """Every claim of its section on each family of ``families`` (default:
    those of SECTION_OF that have a layout in the runs), in CLAIMS order,
    the 5.1 families first."""
    by_layout = layouts(runs, absent)
    present = {fam for fam, _ in by_layout}
    chosen = [f for f in SECTION_OF if f in present] if families is None else list(families)
    for f in chosen:
        if f not in SECTION_OF:
            raise ValueError(f"no claims for family {f!r}: the claims are tested on {', '.join(SECTION_OF)}")
    chosen.sort(key=lambda f: SECTION_OF[f])
    return [rate(c, f, by_layout) for f in chosen for c in CLAIMS if c.section == SECTION_OF[f]]


def hand_made_rates(runs: Iterable[dict], absent: Iterable[tuple[str, int, str]] = ()) -> list[ClaimRate]:
    """The claims on the hand-made layouts (runs of experiment=paper_5_1 and
    paper_5_2): each seed is a layout, so the fraction is over SA's draws."""
    runs = list(runs)
    present = {fam for fam, _ in layouts(runs, absent)}
    return claim_rates(runs, [f for f in HAND_MADE.values() if f in present], absent)
