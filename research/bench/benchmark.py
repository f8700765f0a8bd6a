"""``python -m research.bench [--quick] [--out runs/bench/bench.json]``: the
performance benchmark.

Wall-clock timing lives here, never in the tests. One run measures, on this
machine, and prints as markdown (and writes as JSON, atomically):

1. ``step_cost``: the wall time of one planner step [us] (q10, q90 over
   ``repeats`` calls on the same observation and state, the median the
   lowest of ``BLOCKS`` block medians: every cell of sections 1 and 2 is
   timed in blocks, one block of each per pass over all of them) for every
   planner in ``research.planners.REGISTRY`` at N = 2, 10, 100, 1000, 10000
   obstacle discs, static and moving, one fixed seeded scene per N and kind
   (``scene``). iapf_mvvo is measured twice: as it starts (mode iapf) and
   forced into its MVVO mode (``planner_state``). A planner whose build raises
   a ConfigError (an optional dependency missing) is listed in ``skipped``;
   a size whose planner reset would take too long, in ``skipped_cells``.
2. ``orca_reference``: RVO2's ``do_step`` through pyrvo on the same scenes:
   the robot plus N obstacle agents, every agent running ORCA, so one
   do_step updates all N + 1 agents (the way the ORCA numbers we compare
   against were taken). ``targets``: iapf / ORCA at N = 100 and 1000 (<= 1),
   MVVO (vo_mv, iapf_mvvo in MVVO mode) / ORCA at 100 and 1000 (<= 2),
   cost(10000) / cost(1000) per planner (< 10), from ``growth``: the two
   sizes timed in pairs of back-to-back rounds of a few ms
   (``growth_ratios``), since the machine's speed moves over seconds.
3. ``logging``: the paper's 5.1 episode (two_static) with iapf, iapf_sa and
   iapf_mvvo, fully logged vs not logged (median over repeats, the two interleaved, after one
   warm-up of each): ratio (<= 3) and the logging cost per step [us].
4. ``sweep``: the 200-job sweep ``python -m research.run -m
   experiment=benchmark seed='range(0,5)'`` (8 planners x 5 families x 5
   seeds = 200 jobs; ``--quick``: iapf and iapf_mvvo, one seed, 10 jobs)
   into a temporary sweep dir, with ``hydra.launcher.n_jobs=1`` and ``=2``,
   each in a fresh process, ``--sweep-repeats`` times interleaved (default
   ``SWEEP_REPEATS``); speed-up (>= 1.6) of the fastest run of each, and of
   the medians. With ``--joblib``, the same sweep once each through Hydra's
   joblib launcher, for comparison. When the target is missed (full run),
   ``sweep.overhead`` breaks one job down (process start-up, the episode
   itself, its log).
5. ``benchmark``: ``python -m research.run -m experiment=benchmark`` as its
   file has it on SWEEP_FAMILIES (800 jobs, every core) into a temporary sweep dir, once: the
   time to its first job (the earliest mtime of a job's ``job.json``, which
   the run writes as it claims its directory, minus the command's start,
   <= 10 s) and its wall
   time (<= 180 s). Not run with ``--quick`` (null).
6. ``first_run``: the README's main command ``python -m research.run``
   (iapf_mvvo on two_static, logged) in a fresh copy of the tree (a git
   worktree of HEAD, removed after; outside a git checkout a copy of
   ``FRESH_COPY`` without ``__pycache__``), run from the copy (so that it
   imports the copy's package) with NUMBA_CACHE_DIR an empty temporary
   dir: the first run (compiling, <= 30 s), then a second (loading that
   cache, <= 3 s), and whether the first said "compiling" on stderr, with
   ``--python``'s interpreter (default this one): give that of an
   environment installed as the README says (``pip install -e .``, no test
   extras) to time what a newcomer runs. The planner steps above are timed
   in this process after their own warm-up, so they never include a compile.
7. ``long_episode``: peak RSS [KiB] and .rrd size of one fully logged
   ``--long-steps`` episode among 1000 static discs, in a subprocess (< 1 GiB).
8. ``machine``: CPU, cores, RAM, Python, numpy, numba, rerun, pyrvo, git commit.

Every target (name, case, value, limit, comparison, met) is a row of the
report's targets table; a yes/no target has a bool value and limit.

JSON keys: ``machine``, ``options``, ``step_cost`` (rows: planner, mode, n,
moving, median_us, q10_us, q90_us, repeats, reset_s, block_medians_us), ``skipped`` (planner,
reason), ``skipped_cells`` (planner, mode, n, moving, reason: a reset too slow),
``orca_reference`` (rows: n, moving, agents, median_us, q10_us, q90_us,
repeats, block_medians_us), ``growth`` (rows: planner, mode, moving, ratio, q10, q90, rounds,
calls_small, calls_large, table_ratio; [] without N = 10000), ``targets`` (rows: name, kind (the
case), value, limit, comparison, met), ``logging`` (rows: planner, steps, unlogged_ms, logged_ms, ratio,
log_us_per_step), ``sweep`` (jobs, command, repeats, runs: [workers, repeat, seconds,
wall_clock_s (the same span on the wall clock, which file mtimes use), cpu_s, cores_used,
load_before, first_job_s, jobs, jobs_failed, mean_job_s, jobs_in_flight, span_s, episodes_per_s], best_s: {"1", "2"}, speedup, speedup_median, speedup_of_the_jobs (the shortest spans'
ratio), joblib: null or {command, runs, speedup}, overhead: null or the breakdown of
``sweep_overhead``), ``benchmark`` (null with --quick, else command and a run's keys: seconds,
wall_clock_s, cpu_s, cores_used, load_before, first_job_s, jobs, jobs_failed, mean_job_s, jobs_in_flight, span_s),
``first_run`` (command, python, copy, commit, cold_s, warm_s, says_compiling, says_compiling_at_s,
compiled_the_copy, cache_bytes), ``long_episode`` (steps, requested_steps,
obstacles, planner, outcome, seconds, peak_rss_kib, peak_rss_children_kib,
rrd_bytes), with ``--profile`` also ``profile``
(the slowest step's top functions by own time). Times in us, ms or s as named.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import hashlib
import json
import math
import os
import platform
import re
import resource
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from importlib import metadata
from typing import Callable
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from research.config import ConfigError, GoalConfig, ObstacleConfig, RobotConfig, ScenarioConfig, SimConfig
from research.config import register_configs, to_run_config
from research.episode.metrics import write_json_atomic
from research.planners import REGISTRY, build_planner
from research.world.scenario import build_scenario
from research.episode.simulate import simulate
from research.bench import scenes
from research.bench.scenes import DT, RADIUS_RANGE
from research.sweep.progress import read_progress

ROOT = Path(__file__).resolve().parents[2]  # the tree: research/, conf/, pyproject.toml
CONF = ROOT / "conf"
DEFAULT_OUT = Path("runs/bench/bench.json")

SIZES = (2, 10, 100, 1000, 10000)
QUICK_SIZES = (2, 10, 100, 1000)
KINDS = ("static", "moving")
# Every cell of sections 1 and 2 is timed in this many blocks, one block of
# each cell per pass over all of them; a cell's median is the lowest of its
# blocks' medians. A burst of other work on a shared machine (a few
# seconds, enough to slow every moving cell of one planner by half) then
# lands on one block of the cells it meets, not on all their calls, and a
# ratio of two cells is not decided by which of them it met.
BLOCKS = 3
# cost(10000) / cost(1000) is timed apart, in pairs: rounds of a few calls at
# N = 1000 and a few at N = 10000, back to back (``growth_ratios``). A
# virtual machine's speed can move in phases of a second or more (the same
# IAPF field over 1000 discs taking anything from 1x to 2.5x its fastest
# time, each level for 0.5-10 s): a block of 0.03 s at N = 1000 can fall
# in a fast phase that a block of 0.2 s at N = 10000 does not, and the ratio
# of the block medians then measures the phases. A round lasts a few ms, so
# both of its sides run in the same phase; the ratio is the median over rounds.
GROWTH_ROUND_US = 1500.0  # [us] timed calls on each side of a round (at least GROWTH_MIN_CALLS)
GROWTH_MIN_CALLS = 3  # calls per side and round: a median needs a few
GROWTH_BUDGET_S = 0.4  # [s] of timed calls per planner, mode and kind
GROWTH_ROUNDS = (15, 200)  # fewest and most rounds
GROWTH_SIZES = (1000, 10000)

# The ORCA reference: every agent (robot and obstacles) runs ORCA with these
# RVO2 parameters. 10 neighbours is RVO2's usual value. The 1 m neighbourhood
# keeps an agent's neighbours to the discs it could meet within a step or
# two on these scenes; do_step grows quickly with it (about 3x at 2 m), so
# the ratios below hold for this neighbourhood.
ORCA_NEIGHBOR_DIST = 1.0  # [m]
ORCA_MAX_NEIGHBORS = 10
ORCA_TIME_HORIZON = 2.0  # [s]
ORCA_TIME_HORIZON_OBST = 1.0  # [s]

# The paper's 5.1 case for the logging cost.
LOG_SCENARIO = "two_static"
LOG_PLANNERS = ("iapf", "iapf_sa", "iapf_mvvo")

# The long episode: 1000 static discs on both sides of the robot's straight
# way to a goal it never reaches, no stuck rule: it lasts exactly the steps asked.
LONG_OBSTACLES = 1000
LONG_CORRIDOR = 2.0  # [m] half-width of the free lane along y = 0
LONG_BAND = 10.0  # [m] discs lie within this distance of y = 0

# The families the sweeps below run: the targets are set for the 200 and 800
# jobs of 8 planners on these 5 families. experiment=benchmark's circle_crossing
# (reactive agents) and antipodal (several robots) are not in them: an
# antipodal job runs a planner per robot, a different cost per job.
SWEEP_FAMILIES = ("random_clutter", "crossing", "crowd", "traps", "corridor")
# The throughput sweep: the 200 jobs, experiment=benchmark over 5
# seeds (8 planners x 5 families x 5 seeds); quick: 10 jobs.
SWEEP_SEEDS = 5
QUICK_SWEEP_SEEDS = 1
QUICK_SWEEP_PLANNERS = ("iapf", "iapf_mvvo")
# Runs per worker count, interleaved. Two, not three: a 200-job run with one
# worker takes 1.5-2 minutes, and a third pair would add some 3 minutes to
# the bench for a minimum over three instead of two.
SWEEP_REPEATS = 2

# What a fresh copy of a tree that is not a git checkout holds (section 6).
FRESH_COPY = ("research", "conf", "hydra_plugins", "paper_figures", "pyproject.toml")

TARGETS = {  # name: (limit, comparison); the redesign issue's, and the memory bound of the long episode
    "iapf / ORCA": (1.0, "<="),
    "MVVO / ORCA": (2.0, "<="),
    "cost(10000) / cost(1000)": (10.0, "<"),
    "logged / unlogged episode": (3.0, "<="),
    "sweep speed-up, 2 vs 1 workers": (1.6, ">="),
    "benchmark: time to the first job [s]": (10.0, "<="),
    "benchmark: wall time [s]": (180.0, "<="),
    "first run of a fresh clone [s]": (30.0, "<="),
    "second run [s]": (3.0, "<="),
    "first run says it compiles": (True, "=="),
    "second run says it compiles": (False, "=="),
    "peak RSS of the long episode [MiB]": (1024.0, "<"),
}


# --------------------------------------------------------------------------
# scenes and step timing
# --------------------------------------------------------------------------


def quantiles(us: np.ndarray) -> dict:
    q10, q50, q90 = np.quantile(us, [0.1, 0.5, 0.9])
    return {"median_us": float(q50), "q10_us": float(q10), "q90_us": float(q90), "repeats": int(len(us))}


def repeats_for(estimate_us: float, budget_s: float, lo: int, hi: int) -> int:
    """Calls that fit in budget_s at estimate_us each, within [lo, hi]."""
    return int(min(hi, max(lo, budget_s * 1e6 / max(estimate_us, 1e-3))))


def compose_run_config(overrides: list[str]):
    return to_run_config(compose(config_name="config", overrides=overrides))


def build_registered(name: str):
    cfg = compose_run_config([f"planner={name}"])
    return build_planner(cfg.planner, cfg.gains)


@dataclass
class Cell:
    """One timed cell of sections 1 and 2: its row without the timing, the
    call to time (``time_block(k)``: the wall times [us] of k calls) and the
    calls it gets in all."""

    row: dict
    time_block: Callable[[int], np.ndarray]
    repeats: int
    samples: list = field(default_factory=list)
    block_medians: list = field(default_factory=list)

    def timed_row(self) -> dict:
        """The row: q10, q90 and the repeats over every call, the median the
        lowest of the blocks' medians (``BLOCKS``)."""
        us = np.concatenate(self.samples)
        return {**self.row, **quantiles(us), "median_us": min(self.block_medians),
                "block_medians_us": list(self.block_medians)}


def time_cells(cells: list, blocks: int = BLOCKS, log=print) -> None:
    """``blocks`` passes over ``cells``, each timing one block of every cell
    (its repeats split evenly, at least one call a block)."""
    for b in range(blocks):
        for cell in cells:
            us = cell.time_block(max(1, math.ceil(cell.repeats / blocks)))
            cell.samples.append(us)
            cell.block_medians.append(float(np.median(us)))
        log(f"  timing pass {b + 1} of {blocks} done")


def step_cells(sizes, budget_s: float, lo: int, hi: int, seed: int, reset_limit_s: float,
               log=print) -> tuple[list, list, list]:
    """The cells of ``step_cost``, ``skipped`` (planners that cannot be built)
    and ``skipped_cells`` (section 1). A planner's state is built once per
    scene (``planner_state``, its reset: ORCA's builds RVO2's polygons) and
    its wall time reported as ``reset_s``. A cell is skipped when the reset
    at the previous N, grown as N^2, would take longer than reset_limit_s."""
    scene, planner_state, time_step = scenes.scene, scenes.planner_state, scenes.time_step
    cells, skipped, skipped_cells = [], [], []
    planners = {}
    for name in REGISTRY:
        try:
            planners[name] = build_registered(name)
        except ConfigError as err:
            skipped.append({"planner": name, "reason": str(err)})
            log(f"skipping {name}: {err}")
    for name, planner in planners.items():
        modes = planner.modes if name == "iapf_mvvo" else planner.modes[:1]
        for mode in modes:
            for kind in KINDS:
                moving = kind == "moving"
                last = None  # (n, reset seconds) of the previous size
                for n in sizes:
                    if last is not None and last[1] * (n / last[0]) ** 2 > reset_limit_s:
                        reason = (f"its reset took {last[1]:.1f} s at N={last[0]}: about "
                                  f"{last[1] * (n / last[0]) ** 2:.0f} s expected at N={n} (limit {reset_limit_s:g} s)")
                        skipped_cells.append({"planner": name, "mode": mode, "n": n, "moving": moving,
                                              "reason": reason})
                        log(f"  skipping {name} ({mode}), N={n} {kind}: {reason}")
                        continue
                    obs, rng = scene(n, moving, seed)
                    t0 = time.perf_counter()
                    state = planner_state(planner, obs, rng, mode)
                    reset_s = time.perf_counter() - t0
                    last = (n, reset_s)
                    _, _, diag = planner.step(obs, state)
                    if mode != planner.modes[0] and diag.mode != mode:
                        raise RuntimeError(f"{name} left mode {mode} in the timed step ({diag.mode})")
                    t0 = time.perf_counter()
                    planner.step(obs, state)
                    estimate = (time.perf_counter() - t0) * 1e6
                    cells.append(Cell({"planner": name, "mode": mode, "n": n, "moving": moving, "reset_s": reset_s},
                                      functools.partial(time_step, planner, obs, state),
                                      repeats_for(estimate, budget_s, lo, hi)))
            log(f"  {name} ({mode}) set up")
    return cells, skipped, skipped_cells


def growth_ratios(cells: list, budget_s: float = GROWTH_BUDGET_S, log=print) -> list[dict]:
    """cost(10000) / cost(1000) of every planner, mode and kind with both
    cells, timed in pairs (see ``GROWTH_ROUND_US``): each round times k_small
    calls of the N = 1000 cell and k_large of the N = 10000 cell back to back
    (alternating which goes first), k about ``GROWTH_ROUND_US`` of calls from
    the cell's block median; the ratio of the round is the ratio of its two
    medians, and the row's ``ratio`` the median over rounds (q10, q90 over
    rounds too). ``table_ratio`` is the ratio of the step table's medians,
    for comparison. Needs the cells timed (``time_cells``) first."""
    small_n, large_n = GROWTH_SIZES
    by = {(c.row["planner"], c.row["mode"], c.row["moving"], c.row["n"]): c for c in cells}
    out = []
    for (planner, mode, moving, n), large in by.items():
        small = by.get((planner, mode, moving, small_n))
        if n != large_n or small is None:
            continue
        us_small, us_large = min(small.block_medians), min(large.block_medians)
        k_small = max(GROWTH_MIN_CALLS, math.ceil(GROWTH_ROUND_US / us_small))
        k_large = max(GROWTH_MIN_CALLS, math.ceil(GROWTH_ROUND_US / us_large))
        lo, hi = GROWTH_ROUNDS
        rounds = int(min(hi, max(lo, budget_s * 1e6 / (k_small * us_small + k_large * us_large))))
        ratios = np.empty(rounds)
        for i in range(rounds):
            if i % 2:
                b = float(np.median(large.time_block(k_large)))
                a = float(np.median(small.time_block(k_small)))
            else:
                a = float(np.median(small.time_block(k_small)))
                b = float(np.median(large.time_block(k_large)))
            ratios[i] = b / a
        q10, q50, q90 = np.quantile(ratios, [0.1, 0.5, 0.9])
        out.append({"planner": planner, "mode": mode, "moving": moving, "ratio": float(q50), "q10": float(q10),
                    "q90": float(q90), "rounds": rounds, "calls_small": k_small, "calls_large": k_large,
                    "table_ratio": us_large / us_small})
    log(f"  growth: {len(out)} pairs of N = {small_n} and {large_n} timed in rounds")
    return out


def profile_step(row: dict, seed: int, calls: int, top: int = 15) -> dict:
    """cProfile of ``calls`` steps of the planner, mode and scene of a
    step_cost row: the ``top`` functions by own time."""
    import cProfile
    import pstats

    scene, planner_state = scenes.scene, scenes.planner_state
    planner = build_registered(row["planner"])
    obs, rng = scene(row["n"], row["moving"], seed)
    state = planner_state(planner, obs, rng, row["mode"])
    planner.step(obs, state)
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(calls):
        planner.step(obs, state)
    prof.disable()
    stats = pstats.Stats(prof).stats  # (file, line, name) -> (primitive calls, calls, tottime, cumtime, callers)
    entries = sorted(stats.items(), key=lambda kv: kv[1][2], reverse=True)[:top]
    total = sum(v[2] for v in stats.values())

    def where(key):
        file, line, name = key
        try:
            file = str(Path(file).resolve().relative_to(ROOT))
        except ValueError:
            file = Path(file).name if file != "~" else ""
        return f"{file}:{line}({name})" if file else name

    return {
        "planner": row["planner"], "mode": row["mode"], "n": row["n"], "moving": row["moving"], "calls": calls,
        "total_s": total, "function_calls_per_step": sum(v[1] for v in stats.values()) / calls,
        "top": [{"function": where(k), "calls": v[1], "tottime_s": v[2], "cumtime_s": v[3],
                 "share": v[2] / total if total else 0.0} for k, v in entries],
    }


def orca_cells(sizes, budget_s: float, lo: int, hi: int, seed: int) -> list:
    """The cells of ``orca_reference`` (section 2); [] when pyrvo is not installed."""
    try:
        import pyrvo
    except ImportError:
        return []
    scene = scenes.scene
    cells = []
    for n in sizes:
        for kind in KINDS:
            obs, _ = scene(n, kind == "moving", seed)
            sim = pyrvo.RVOSimulator()
            sim.set_time_step(obs.dt)
            args = (ORCA_NEIGHBOR_DIST, ORCA_MAX_NEIGHBORS, ORCA_TIME_HORIZON, ORCA_TIME_HORIZON_OBST)
            sim.add_agent(tuple(map(float, obs.position)), *args, obs.radius, obs.max_speed,
                          tuple(map(float, obs.velocity)))
            pref = obs.max_speed * (obs.goal - obs.position) / np.hypot(*(obs.goal - obs.position))
            sim.set_agent_pref_velocity(0, tuple(map(float, pref)))
            for c, r, v in zip(obs.obstacle_centers.tolist(), obs.obstacle_radii.tolist(),
                               obs.obstacle_velocities.tolist()):
                j = sim.add_agent(tuple(c), *args, r, max(obs.max_speed, math.hypot(*v)), tuple(v))
                sim.set_agent_pref_velocity(j, tuple(v))
            sim.do_step()
            t0 = time.perf_counter()
            sim.do_step()
            repeats = repeats_for((time.perf_counter() - t0) * 1e6, budget_s, lo, hi)
            for _ in range(repeats // BLOCKS):  # see _time_do_step
                sim.do_step()
            start = [(sim.get_agent_position(j).to_tuple(), sim.get_agent_velocity(j).to_tuple())
                     for j in range(sim.get_num_agents())]
            cells.append(Cell({"n": n, "moving": kind == "moving", "agents": n + 1},
                              functools.partial(_time_do_step, sim, start), repeats))
    return cells


def _time_do_step(sim, start: list, repeats: int) -> np.ndarray:
    """``repeats`` do_steps from the state ``start`` (every agent put back
    at its position and velocity there first, untimed). do_step moves the
    agents and ORCA pushes the scene's close pairs apart, so the cost falls
    as the simulation goes on (at N = 100 moving, a step from the scene
    costs more than twice one some thousand steps later). ``start`` is the
    state after a third of the cell's R calls (``orca_cells``): every block
    times steps R/3 to 2R/3, around the median step of one continuous
    timing of R calls, and all blocks time the same steps (a block started
    where the last one stopped would time cheaper ones)."""
    for j, (position, velocity) in enumerate(start):
        sim.set_agent_position(j, position)
        sim.set_agent_velocity(j, velocity)
    us = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter_ns()
        sim.do_step()
        us[i] = (time.perf_counter_ns() - t0) * 1e-3
    return us


def target(name: str, kind: str, value: float | bool) -> dict:
    """A row of the targets table: ``value`` against ``TARGETS[name]``; a
    yes/no target (``==``) keeps its value a bool. NaN (not measured) misses."""
    limit, cmp = TARGETS[name]
    met = {"<=": value <= limit, "<": value < limit, ">=": value >= limit, "==": value == limit}[cmp]
    value = bool(value) if isinstance(limit, bool) else float(value)
    return {"name": name, "kind": kind, "value": value, "limit": limit, "comparison": cmp, "met": bool(met)}


def step_targets(rows: list, orca: list, growth: list) -> list:
    """The targets of section 2 that the measured sizes allow: the ORCA
    ratios from the step tables' medians, the growth from ``growth_ratios``."""
    cost = {(r["planner"], r["mode"], r["n"], r["moving"]): r["median_us"] for r in rows}
    ref = {(r["n"], r["moving"]): r["median_us"] for r in orca}
    first_mode = {}
    for r in rows:
        first_mode.setdefault(r["planner"], r["mode"])
    out = []
    for kind in KINDS:
        moving = kind == "moving"
        for n in (100, 1000):
            if (n, moving) not in ref:
                continue
            if ("iapf", "iapf", n, moving) in cost:
                out.append(target("iapf / ORCA", f"{kind}, N={n}", cost["iapf", "iapf", n, moving] / ref[n, moving]))
            for planner, mode in (("vo_mv", first_mode.get("vo_mv")), ("iapf_mvvo", "mvvo")):
                if (planner, mode, n, moving) in cost:
                    label = f"{kind}, N={n}, {planner}" + (" (MVVO mode)" if planner == "iapf_mvvo" else "")
                    out.append(target("MVVO / ORCA", label, cost[planner, mode, n, moving] / ref[n, moving]))
    out += [target("cost(10000) / cost(1000)", growth_label(g), g["ratio"]) for g in growth]
    return out


def growth_label(g: dict) -> str:
    kind = "moving" if g["moving"] else "static"
    return f"{kind}, {g['planner']}" + (f" ({g['mode']} mode)" if g["planner"] == "iapf_mvvo" else "")


# --------------------------------------------------------------------------
# logging cost (section 3)
# --------------------------------------------------------------------------


def episode_seconds(cfg, out: Path | None) -> tuple[float, int]:
    """Wall time [s] of one episode, logged to ``out`` (recorder start and
    close included) or not, and its step count."""
    from research.log.writer import Recorder

    scenario = build_scenario(cfg.scenario)
    planner = build_planner(cfg.planner, cfg.gains)
    rng = np.random.default_rng(cfg.seed)
    t0 = time.perf_counter()
    sink = None
    if out is not None:
        sink = Recorder.for_run(out, scenario=scenario, planner=planner, seed=cfg.seed, dt=cfg.sim.dt,
                                config_yaml=f"bench {planner.name}", chunk_steps=cfg.log.chunk_steps)
    episode = simulate(scenario, planner, cfg.sim, rng, seed=cfg.seed, sink=sink)
    return time.perf_counter() - t0, episode.steps


def logging_cost(repeats: int, tmp: Path) -> list:
    rows = []
    for name in LOG_PLANNERS:
        cfg = compose_run_config([f"scenario={LOG_SCENARIO}", f"planner={name}"])
        out = tmp / f"{name}.rrd"
        episode_seconds(cfg, None), episode_seconds(cfg, out)  # warm-up
        # interleaved: a burst of other work on the machine slows one episode
        # of each kind, not several of one kind
        runs = {False: [], True: []}
        for _ in range(repeats):
            for logged in (False, True):
                runs[logged].append(episode_seconds(cfg, out if logged else None))
        times = {logged: float(np.median([s for s, _ in r])) for logged, r in runs.items()}
        steps = runs[False][0][1]
        rows.append({
            "planner": name, "steps": steps, "unlogged_ms": times[False] * 1e3, "logged_ms": times[True] * 1e3,
            "ratio": times[True] / times[False], "log_us_per_step": (times[True] - times[False]) / steps * 1e6,
        })
    return rows


# --------------------------------------------------------------------------
# the sweeps: throughput (section 4) and the 800-job benchmark (section 5)
# --------------------------------------------------------------------------


def benchmark_grid() -> dict[str, list[str]]:
    """The planners and families experiment=benchmark sweeps, from its file
    (conf/experiment/benchmark.yaml), so that the bench follows the experiment."""
    params = OmegaConf.load(CONF / "experiment" / "benchmark.yaml").hydra.sweeper.params
    return {"planner": str(params.planner).split(","), "family": list(SWEEP_FAMILIES)}


def sweep_overrides(seeds: int, planners: tuple[str, ...] = ()) -> tuple[str, ...]:
    """The throughput sweep: experiment=benchmark over ``seeds`` seeds, and
    over ``planners`` only when given (else the experiment's eight)."""
    return (f"seed=range(0,{seeds})", f"family={','.join(SWEEP_FAMILIES)}",
            *((f"planner={','.join(planners)}",) if planners else ()))


def sweep_command(sweep_dir: Path, overrides: tuple[str, ...] = ()) -> list[str]:
    return [sys.executable, "-m", "research.run", "-m", "experiment=benchmark", *overrides,
            f"hydra.sweep.dir={sweep_dir}"]


def shown_command(overrides: tuple[str, ...]) -> str:
    """The command as one types it (``python -m research.run ...``), the sweep dir left out."""
    return shlex.join(["python", *sweep_command(Path("DIR"), overrides)[1:-1]])


def job_configs(sweep_dir: Path) -> list[Path]:
    """Every job's ``job.json`` under a sweep dir (experiment=benchmark nests
    the job dirs as family/planner/seed_N): research.run writes it as the job
    claims its directory, config.yaml and metrics.json as it ends."""
    return sorted(sweep_dir.glob("**/job.json"))


def first_job_s(sweep_dir: Path, started: float) -> float:
    """[s] from ``started`` (time.time() as the command started) to the first
    job's start: the earliest mtime of a job's job.json, which the run writes
    as it claims its directory; NaN without a job."""
    starts = [p.stat().st_mtime for p in job_configs(sweep_dir)]
    return min(starts) - started if starts else math.nan


def job_times(sweep_dir: Path) -> dict:
    """From the job directories of a finished sweep: the mean wall time of a
    job [s] (the run writes job.json as it claims its directory, metrics.json
    as it ends), the span from the first start to the last end [s] and the
    jobs in flight on average over it (2 = two at once throughout)."""
    spans = [(p.stat().st_mtime, (p.parent / "metrics.json").stat().st_mtime)
             for p in job_configs(sweep_dir) if (p.parent / "metrics.json").is_file()]
    if not spans:
        return {"mean_job_s": math.nan, "jobs_in_flight": math.nan, "span_s": math.nan}
    busy = sum(end - start for start, end in spans)
    span = max(end for _, end in spans) - min(start for start, _ in spans)
    return {"mean_job_s": busy / len(spans), "jobs_in_flight": busy / span if span > 0 else 1.0, "span_s": span}


def run_sweep(overrides: tuple[str, ...], sweep_dir: Path) -> dict:
    """Run the sweep in a fresh process: its wall time [s], the CPU time
    [s] of the process and its workers (wait4), the load average before it
    (other work on the machine takes cores from the workers), the time to
    its first job [s], its jobs and failed jobs (the progress callback's
    count) and ``job_times``."""
    load = os.getloadavg()[0]
    err = sweep_dir.with_name(sweep_dir.name + ".stderr")
    sweep_dir.parent.mkdir(parents=True, exist_ok=True)
    with open(err, "w") as f:
        started, t0 = time.time(), time.perf_counter()
        proc = subprocess.Popen(sweep_command(sweep_dir, overrides), cwd=ROOT, stdout=subprocess.DEVNULL,
                                stderr=f, env={**os.environ, "HYDRA_FULL_ERROR": "1"})
        _, status, usage = os.wait4(proc.pid, 0)
        seconds = time.perf_counter() - t0
        # the jobs' times come from file mtimes, which are wall-clock times:
        # they are compared with this, not with ``seconds``, since a virtual
        # machine's wall clock is slewed or stepped against the monotonic one
        wall_clock_s = time.time() - started
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f"the sweep {shown_command(overrides)} failed:\n{err.read_text()[-2000:]}")
    total, markers = read_progress(sweep_dir)
    cpu = usage.ru_utime + usage.ru_stime
    return {"seconds": seconds, "wall_clock_s": wall_clock_s, "cpu_s": cpu, "cores_used": cpu / seconds,
            "load_before": load,
            "first_job_s": first_job_s(sweep_dir, started), "jobs": total if total is not None else len(markers),
            "jobs_failed": sum(m["status"] != "ok" for m in markers.values()), **job_times(sweep_dir)}


def process_seconds(code: str, repeats: int = 3) -> float:
    """Median wall time [s] of ``python -c code`` in a fresh process."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def in_process_jobs(planners: list[str], families: list[str], tmp: Path) -> dict:
    """Per job, seed 0 of every planner and family of the sweep run in this
    process: mean wall and CPU time [s] of composing the job's config as a
    sweep's worker does (Hydra's ``load_configuration``, which its
    ``load_sweep_config`` calls) and of research.run.run (scenario drawn,
    episode, log, metrics), with the log and without it. Measured as in a
    warmed-up sweep worker: after one untimed job per planner (the first
    loading) and with what this process holds frozen out of the collector's
    scans."""
    import gc

    from hydra.core.global_hydra import GlobalHydra

    loader = GlobalHydra.instance().config_loader()
    times: dict[str, list] = {}
    gc.freeze()
    try:
        _in_process_jobs(planners, families, tmp, loader, times)
    finally:
        gc.unfreeze()
    return {k: float(np.mean(v)) for k, v in times.items()}


def _in_process_jobs(planners: list[str], families: list[str], tmp: Path, loader, times: dict) -> None:
    from hydra.types import RunMode
    from omegaconf import open_dict, read_write

    from research.run import run

    for planner in planners:
        for timed, family in ((False, families[0]), *((True, f) for f in families)):  # first: the untimed job
            for logged in (True, False):
                w0, c0 = time.perf_counter(), time.process_time()
                cfg = loader.load_configuration(config_name="config", run_mode=RunMode.RUN, overrides=[
                    "experiment=benchmark", f"family={family}", f"planner={planner}", "seed=0",
                    f"log.enabled={str(logged).lower()}"])
                with read_write(cfg), open_dict(cfg):
                    del cfg["hydra"]  # what a job's task function gets (hydra.core.utils.run_job)
                cfg = to_run_config(cfg)
                w1, c1 = time.perf_counter(), time.process_time()
                run(cfg, tmp / f"{planner}_{family}_{logged}_{timed}", f"bench sweep {planner} {family}")
                w2, c2 = time.perf_counter(), time.process_time()
                if not timed:
                    continue
                name = "logged" if logged else "unlogged"
                for key, value in ((f"compose_{name}_s", w1 - w0), (f"compose_{name}_cpu_s", c1 - c0),
                                   (f"run_{name}_s", w2 - w1), (f"run_{name}_cpu_s", c2 - c1)):
                    times.setdefault(key, []).append(value)


def sweep_throughput(seeds: int, planners: tuple[str, ...], tmp: Path, diagnose: bool, repeats: int,
                     joblib: bool = False, log=print) -> dict:
    """The sweep of ``sweep_overrides(seeds, planners)`` with 1 and with 2
    workers, ``repeats`` times each, the two interleaved (a burst of other
    work on the machine then slows one run of each, not all runs of one).
    The speed-up is the ratio of the fastest runs, as timeit takes the
    fastest of its repeats: other work can only add time.
    ``speedup_median`` is the ratio of the medians. With ``joblib``, the
    same sweep once each through Hydra's joblib launcher."""
    overrides = sweep_overrides(seeds, planners)

    def one(workers: int, repeat: int, launcher: tuple[str, ...] = ()) -> dict:
        name = "joblib" if launcher else "local"
        r = run_sweep((*launcher, *overrides, f"hydra.launcher.n_jobs={workers}"),
                      tmp / f"sweep_{name}_{workers}_{repeat}")
        log(f"  sweep through {name}, {workers} worker(s): {r['seconds']:.1f} s, {r['cores_used']:.2f} cores "
            f"busy, {r['jobs_in_flight']:.2f} jobs in flight")
        return {"workers": workers, "repeat": repeat, **r, "episodes_per_s": r["jobs"] / r["seconds"]}

    runs = [one(workers, repeat) for repeat in range(repeats) for workers in (1, 2)]
    best = {w: min((r for r in runs if r["workers"] == w), key=lambda r: r["seconds"]) for w in (1, 2)}
    median = {w: float(np.median([r["seconds"] for r in runs if r["workers"] == w])) for w in (1, 2)}
    result = {"jobs": runs[0]["jobs"], "command": shown_command((*overrides, "hydra.launcher.n_jobs=N")),
              "repeats": repeats, "runs": runs, "best_s": {str(w): best[w]["seconds"] for w in (1, 2)},
              "speedup": best[1]["seconds"] / best[2]["seconds"], "speedup_median": median[1] / median[2],
              # the jobs' span: from the first job's start to the last one's end (no start-up, no
              # warm-up: one worker or two warm up before their first job; no exit)
              "speedup_of_the_jobs": min(r["span_s"] for r in runs if r["workers"] == 1)
              / min(r["span_s"] for r in runs if r["workers"] == 2),
              "joblib": None, "overhead": None}
    if joblib:
        launcher = ("hydra/launcher=joblib",)
        other = [one(workers, 0, launcher) for workers in (1, 2)]
        result["joblib"] = {"command": shown_command((*launcher, *overrides, "hydra.launcher.n_jobs=N")),
                            "runs": other, "speedup": other[0]["seconds"] / other[1]["seconds"]}
    if diagnose and not target("sweep speed-up, 2 vs 1 workers", "", result["speedup"])["met"]:
        log("  the speed-up is missed: measuring the per-job overhead")
        grid = benchmark_grid()
        result["overhead"] = sweep_overhead([best[1], best[2]], list(planners) or grid["planner"], grid["family"],
                                            tmp)
    return result


def sweep_overhead(runs: list, planners: list[str], families: list[str], tmp: Path) -> dict:
    """Where the sweep's time goes, in CPU time as well as wall time (the
    CPU time does not grow when other work takes the cores). A sweep of one
    job per worker count is the fixed start-up (Python, Hydra, imports, the
    worker's warm-up: a sweep of one job starts one worker, whatever n_jobs).
    The rest of a sweep, divided by its other jobs, is the cost of one job,
    set against the sweep's jobs in this process (``in_process_jobs``).
    ``ideal_speedup``: what these CPU costs allow on two free cores."""
    jobs = runs[0]["jobs"]
    one = {w: run_sweep(("seed=range(0,1)", "planner=iapf", "family=random_clutter", f"hydra.launcher.n_jobs={w}"),
                        tmp / f"sweep_small_{w}") for w in (1, 2)}
    job = in_process_jobs(planners, families, tmp / "in_process")
    per_job = {r["workers"]: (r["seconds"] - one[r["workers"]]["seconds"]) / (jobs - 1) for r in runs}
    per_job_cpu = {r["workers"]: (r["cpu_s"] - one[r["workers"]]["cpu_s"]) / (jobs - 1) for r in runs}
    start = process_seconds("pass")
    serial = one[1]["cpu_s"] + (jobs - 1) * per_job_cpu[1]
    parallel = one[2]["cpu_s"] + (jobs - 1) * per_job_cpu[2] / 2  # the start-up counted as if serial
    return {
        "python_start_s": start,
        "import_research_run_s": process_seconds("import research.run") - start,
        "import_rerun_s": process_seconds("import rerun") - start,
        "sweep_of_one_job_s": {str(w): r["seconds"] for w, r in one.items()},
        "sweep_of_one_job_cpu_s": {str(w): r["cpu_s"] for w, r in one.items()},
        "per_job_s": {str(w): v for w, v in per_job.items()},
        "per_job_cpu_s": {str(w): v for w, v in per_job_cpu.items()},
        "in_process": job,
        # CPU per job in the one-worker sweep beyond composing its config and
        # running it: Hydra's job set-up (its logging) and the launcher
        "per_job_overhead_cpu_s": per_job_cpu[1] - job["compose_logged_cpu_s"] - job["run_logged_cpu_s"],
        "ideal_speedup": serial / parallel,
    }


def benchmark_sweep(tmp: Path) -> dict:
    """The experiment as its file has it (every planner and seed, on every
    core) on SWEEP_FAMILIES, once: its wall time and the time to its first job."""
    overrides = (f"family={','.join(SWEEP_FAMILIES)}",)
    return {"command": shown_command(overrides), **run_sweep(overrides, tmp / "benchmark")}


def benchmark_targets(b: dict) -> list:
    case = f"{b['jobs']} jobs, every core"
    return [target("benchmark: time to the first job [s]", case, b["first_job_s"]),
            target("benchmark: wall time [s]", case, b["seconds"])]


# --------------------------------------------------------------------------
# the first run of a fresh clone (section 6)
# --------------------------------------------------------------------------


def is_git_checkout(root: Path) -> bool:
    """Whether ``root`` is the top of a git work tree (not a folder inside another's)."""
    try:
        top = subprocess.run(["git", "-C", str(root), "rev-parse", "--show-toplevel"], capture_output=True,
                             text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return False
    return Path(top).resolve() == root.resolve()


@contextlib.contextmanager
def fresh_copy(root: Path, dest: Path):
    """The tree at ``root`` as a fresh clone has it, at ``dest``, for the
    ``with`` block: in a git checkout, a worktree of HEAD (the committed
    tree, no uncommitted edits, no ``__pycache__``: numba's cache next to
    the sources included), removed after; else a copy of ``FRESH_COPY``
    without the ``__pycache__`` folders."""
    if is_git_checkout(root):
        subprocess.run(["git", "-C", str(root), "worktree", "add", "--detach", str(dest), "HEAD"],
                       capture_output=True, check=True)
        try:
            yield dest
        finally:
            subprocess.run(["git", "-C", str(root), "worktree", "remove", "--force", str(dest)],
                           capture_output=True, check=True)
        return
    dest.mkdir(parents=True)
    for name in FRESH_COPY:
        if (root / name).is_dir():
            shutil.copytree(root / name, dest / name, ignore=shutil.ignore_patterns("__pycache__"))
        elif (root / name).is_file():
            shutil.copy2(root / name, dest / name)
    yield dest


THIS_ONE = "this interpreter's"  # the first run's environment when --python is not given


def first_run_call(copy: Path, cache: Path, python: str = sys.executable) -> dict:
    """The README's main command in ``copy`` with the interpreter ``python``:
    with cwd = the copy, ``python -m`` imports the copy's package ahead of
    the installed one; numba's cache in ``cache`` (NUMBA_CACHE_DIR)."""
    return {"args": [python, "-m", "research.run"], "cwd": copy,
            "env": {**os.environ, "NUMBA_CACHE_DIR": str(cache)}}


def timed_run(call: dict) -> dict:
    """Wall time [s] of the command of ``call`` (``first_run_call``), and
    when [s after its start] it first wrote a line containing "compiling"
    (any case) on stderr, None if never."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(call["args"], cwd=call["cwd"], env=call["env"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    said, tail = None, []
    for line in proc.stderr:
        if said is None and "compiling" in line.lower():
            said = time.perf_counter() - t0
        tail = [*tail[-20:], line]
    proc.wait()
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(call['args'][1:])} in {call['cwd']} failed:\n{''.join(tail)}")
    return {"seconds": seconds, "says_compiling_at_s": said}


def numba_cache_of(cache: Path, maths: Path) -> Path:
    """Where numba, given NUMBA_CACHE_DIR = ``cache``, keeps the kernels of
    the sources in ``maths``: a folder named after that folder and the sha1
    of its absolute path (numba's _UserProvidedCacheLocator)."""
    return cache / f"{maths.name}_{hashlib.sha1(str(maths).encode()).hexdigest()}"


def first_run(tmp: Path, log=print, python: str = sys.executable) -> dict:
    """``python -m research.run`` in a fresh copy of the tree (``fresh_copy``)
    with an empty numba cache: the first run (compiling), then a second one
    (loading the cache). ``compiled_the_copy``: the cache holds the copy's
    kernels, so the copy's package ran, not the installed one."""
    cache = tmp / "numba_cache"
    with fresh_copy(ROOT, tmp / "fresh_clone") as copy:
        call = first_run_call(copy, cache, python)
        commit = subprocess.run(["git", "-C", str(copy), "rev-parse", "HEAD"], capture_output=True,
                                text=True).stdout.strip() or None
        cold = timed_run(call)
        log(f"  first run: {cold['seconds']:.1f} s")
        warm = timed_run(call)
        compiled_the_copy = numba_cache_of(cache, (copy / "research" / "maths").resolve()).is_dir()
    return {"command": "python -m research.run",
            "python": THIS_ONE if python == sys.executable else "--python's",
            "copy": "git worktree of HEAD" if commit else "copied files",
            "commit": commit, "cold_s": cold["seconds"], "warm_s": warm["seconds"],
            "says_compiling": cold["says_compiling_at_s"] is not None,
            "says_compiling_at_s": cold["says_compiling_at_s"], "compiled_the_copy": compiled_the_copy,
            "warm_says_compiling": warm["says_compiling_at_s"] is not None,
            "cache_bytes": sum(f.stat().st_size for f in cache.rglob("*") if f.is_file())}


def first_run_targets(f: dict) -> list:
    return [target("first run of a fresh clone [s]", "python -m research.run, empty numba cache", f["cold_s"]),
            target("second run [s]", "python -m research.run, numba cache present", f["warm_s"]),
            target("first run says it compiles", "a line with \"compiling\" on stderr", f["says_compiling"]),
            # the line is for a compile, not for a slow load of the cache
            target("second run says it compiles", "a line with \"compiling\" on stderr", f["warm_says_compiling"])]


# --------------------------------------------------------------------------
# the long episode (section 7)
# --------------------------------------------------------------------------


def long_scenario(steps: int, seed: int) -> ScenarioConfig:
    """LONG_OBSTACLES static discs beside the straight lane from the robot to
    a goal it cannot reach within ``steps`` steps; max_time = steps * DT."""
    rng = np.random.default_rng(seed)
    length = 0.5 * steps * DT + 10.0  # [m] the robot's whole run at max_speed, and some
    x = rng.uniform(0.0, length, LONG_OBSTACLES)
    y = rng.choice([-1.0, 1.0], LONG_OBSTACLES) * rng.uniform(LONG_CORRIDOR, LONG_BAND, LONG_OBSTACLES)
    r = rng.uniform(*RADIUS_RANGE, LONG_OBSTACLES)
    obstacles = [ObstacleConfig(center=[float(a), float(b)], radius=float(c)) for a, b, c in zip(x, y, r)]
    return ScenarioConfig(
        name=f"long_{LONG_OBSTACLES}", robot=RobotConfig(start=[-1.0, 0.0]),
        goal=GoalConfig(position=[2.0 * length + 100.0, 0.0]), obstacles=obstacles, max_time=steps * DT,
    )


def long_child(steps: int, out: Path) -> int:
    """In the measured subprocess: the long episode, iapf, fully logged."""
    from research.log.writer import Recorder

    register_configs()
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        cfg = compose_run_config(["planner=iapf"])
    scenario = build_scenario(long_scenario(steps, seed=0))
    planner = build_planner(cfg.planner, cfg.gains)
    sim = SimConfig(dt=DT, stuck_window=1e12, max_steps=steps + 1)
    t0 = time.perf_counter()
    recorder = Recorder.for_run(out, scenario=scenario, planner=planner, seed=0, dt=DT, config_yaml="bench long",
                                chunk_steps=cfg.log.chunk_steps)
    episode = simulate(scenario, planner, sim, np.random.default_rng(0), sink=recorder)
    seconds = time.perf_counter() - t0
    print(json.dumps({"outcome": episode.outcome, "steps": episode.steps, "seconds": seconds}))
    return 0


def long_episode(steps: int, tmp: Path) -> dict:
    """Run long_child in a subprocess; its own peak RSS from wait4."""
    out = tmp / "long.rrd"
    stdout = tmp / "long.out"
    with open(stdout, "w") as f:
        proc = subprocess.Popen([sys.executable, "-m", "research.bench", "--long-child", str(steps), str(out)],
                                cwd=ROOT, stdout=f, stderr=subprocess.PIPE, text=True)
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"the long episode failed: {proc.stderr.read()[-2000:]}")
    child = json.loads(stdout.read_text().strip().splitlines()[-1])
    return {
        "steps": child["steps"], "requested_steps": steps, "obstacles": LONG_OBSTACLES, "planner": "iapf",
        "outcome": child["outcome"], "seconds": child["seconds"],
        "peak_rss_kib": int(usage.ru_maxrss),  # KiB on Linux: this child's, from wait4
        "peak_rss_children_kib": int(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss),
        "rrd_bytes": out.stat().st_size,
    }


# --------------------------------------------------------------------------
# the machine (section 8)
# --------------------------------------------------------------------------


def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def machine() -> dict:
    cpu = None
    try:
        found = re.search(r"^model name\s*:\s*(.+)$", Path("/proc/cpuinfo").read_text(), re.M)
        cpu = found.group(1).strip() if found else None
    except OSError:
        pass
    ram = None
    try:
        found = re.search(r"^MemTotal:\s*(\d+) kB", Path("/proc/meminfo").read_text(), re.M)
        ram = int(found.group(1)) * 1024 if found else None
    except OSError:
        pass

    def git(*args: str) -> str | None:
        try:
            return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return None

    status = git("status", "--porcelain", "--untracked-files=no")
    return {
        "cpu": cpu or platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "usable_cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "ram_bytes": ram,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "rerun": _version("rerun-sdk"),
        "pyrvo": _version("pyrvo"),
        "numba": _version("numba"),
        "hydra": _version("hydra-core"),
        "git_commit": git("rev-parse", "HEAD"),
        "git_dirty": bool(status) if status is not None else None,
        "date_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
        "load_average": list(os.getloadavg()),
    }


# --------------------------------------------------------------------------
# the report
# --------------------------------------------------------------------------


def _us(v: float) -> str:
    return f"{v:.0f}" if v >= 100 else f"{v:.1f}" if v >= 10 else f"{v:.2f}"


def _cell(r: dict) -> str:
    return f"{_us(r['median_us'])} ({_us(r['q10_us'])}-{_us(r['q90_us'])})"


def _sweep_table(runs: list) -> list[str]:
    lines = ["| workers | run | wall [s] | first job [s] | episodes / s | CPU [s] | cores busy | load average before "
             "| job [s] | jobs in flight | failed jobs |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        lines.append(f"| {r['workers']} | {r['repeat'] + 1} | {r['seconds']:.1f} | {r['first_job_s']:.1f} | "
                     f"{r['episodes_per_s']:.2f} | {r['cpu_s']:.1f} | {r['cores_used']:.2f} | {r['load_before']:.2f} | "
                     f"{r['mean_job_s']:.3f} | {r['jobs_in_flight']:.2f} | {r['jobs_failed']} |")
    return lines


def _value(v: float | bool, spec: str = ".3g") -> str:
    return ("yes" if v else "no") if isinstance(v, bool) else format(v, spec)


def render(result: dict) -> str:
    m, lines = result["machine"], []
    ram = f"{m['ram_bytes'] / 2**30:.1f} GiB" if m["ram_bytes"] else "?"
    dirty = " (with uncommitted changes)" if m["git_dirty"] else ""
    lines += [
        f"# research.bench, {m['date_utc']} UTC", "",
        f"- machine: {m['cpu']}, {m['cores']} cores ({m['usable_cores']} usable), {ram} RAM",
        f"- Python {m['python']}, numpy {m['numpy']}, numba {m.get('numba')}, rerun-sdk {m['rerun']}, pyrvo {m['pyrvo']}, "
        f"hydra-core {m['hydra']}",
        f"- git {m['git_commit']}{dirty}",
        f"- load average at the start: {', '.join(f'{x:.2f}' for x in m['load_average'])} (other work on the "
        "machine slows every number below)",
        f"- scenes from {result['options']['scenes']}; {'quick run' if result['options']['quick'] else 'full run'}",
        "",
    ]
    rows, sizes = result["step_cost"], result["options"]["sizes"]
    orca = {(r["n"], r["moving"]): r for r in result["orca_reference"]}
    for kind in KINDS:
        moving = kind == "moving"
        lines += [f"## Planner step [us], {kind} obstacles: median (q10-q90)", "",
                  "| planner | " + " | ".join(f"N={n}" for n in sizes) + " |",
                  "|---|" + "---|" * len(sizes)]
        for planner, mode in dict.fromkeys((r["planner"], r["mode"]) for r in rows):
            label = planner if planner != "iapf_mvvo" else f"iapf_mvvo ({mode} mode)"
            cells = {r["n"]: _cell(r) for r in rows if (r["planner"], r["mode"], r["moving"]) == (planner, mode, moving)}
            for c in result["skipped_cells"]:
                if (c["planner"], c["mode"], c["moving"]) == (planner, mode, moving):
                    cells[c["n"]] = "skipped: reset too slow"
            lines.append(f"| {label} | " + " | ".join(cells.get(n, "") for n in sizes) + " |")
        if orca:
            cells = [_cell(orca[n, moving]) if (n, moving) in orca else "" for n in sizes]
            lines.append("| ORCA reference: RVO2 do_step, N+1 agents | " + " | ".join(cells) + " |")
        lines.append("")
    lines += [f"Median: the lowest of {BLOCKS} block medians (every cell is timed in {BLOCKS} blocks, one block "
              "of each per pass over all cells, the ORCA reference's included); q10-q90: over all its calls.", ""]
    for s in result["skipped"]:
        lines.append(f"- skipped {s['planner']}: {s['reason']}")
    for c in result["skipped_cells"]:
        kind = "moving" if c["moving"] else "static"
        lines.append(f"- skipped {c['planner']} ({c['mode']} mode), N={c['n']} {kind}: {c['reason']}")
    slow = [r for r in rows if r["reset_s"] >= 1.0]
    if slow:
        lines.append("- planner resets of 1 s or more (not in the step times): " + ", ".join(
            f"{r['planner']} N={r['n']} {'moving' if r['moving'] else 'static'} {r['reset_s']:.1f} s" for r in slow))
    if orca:
        lines += ["", f"ORCA reference: pyrvo RVOSimulator with the robot and N obstacle agents, every agent "
                      f"running ORCA (neighbor_dist {ORCA_NEIGHBOR_DIST} m, max_neighbors {ORCA_MAX_NEIGHBORS}, "
                      f"time_horizon {ORCA_TIME_HORIZON} s): one do_step updates all N+1 agents, while a planner "
                      "step computes the robot's command only.", ""]
    else:
        lines += ["", "ORCA reference: pyrvo is not installed, no reference.", ""]

    if result.get("growth"):
        small_n, large_n = GROWTH_SIZES
        lines += [f"## Growth: cost(N={large_n}) / cost(N={small_n}), timed in pairs", "",
                  "| case | ratio: median (q10-q90) over rounds | rounds | calls per round | from the tables |",
                  "|---|---|---|---|---|"]
        for g in result["growth"]:
            lines.append(f"| {growth_label(g)} | {g['ratio']:.2f} ({g['q10']:.2f}-{g['q90']:.2f}) | {g['rounds']} | "
                         f"{g['calls_small']} + {g['calls_large']} | {g['table_ratio']:.2f} |")
        lines += ["", f"A round times a few calls at N={small_n}, then a few at N={large_n} (or the other way "
                      f"round), about {GROWTH_ROUND_US / 1000:g} ms each: both in the same phase of the machine's speed, which moves over "
                      "seconds. The target uses this ratio; from the tables: the ratio of the step tables' medians, "
                      "whose blocks at the two sizes ran at different times.", ""]
    lines += ["## Targets", "", "| target | case | measured | limit | |", "|---|---|---|---|---|"]
    for t in result["targets"]:
        lines.append(f"| {t['name']} | {t['kind']} | {_value(t['value'])} | {t['comparison']} {_value(t['limit'], 'g')} | "
                     f"{'met' if t['met'] else '**not met**'} |")
    if result["benchmark"] is None:
        lines.append("\nNot measured in a quick run: the 800-job benchmark's two targets.")
    lines.append("")

    lines += [f"## Logging cost: the 5.1 episode ({LOG_SCENARIO}), median of {result['options']['log_repeats']} "
              "after a warm-up, logged and unlogged interleaved", "",
              "| planner | steps | unlogged [ms] | logged [ms] | logged / unlogged | logging [us / step] |",
              "|---|---|---|---|---|---|"]
    for r in result["logging"]:
        lines.append(f"| {r['planner']} | {r['steps']} | {r['unlogged_ms']:.1f} | {r['logged_ms']:.1f} | "
                     f"{r['ratio']:.2f} | {r['log_us_per_step']:.0f} |")
    lines.append("")

    s = result["sweep"]
    lines += [f"## Sweep throughput: {s['jobs']} jobs, N = 1 and 2 workers", "", f"`{s['command']}`", ""]
    lines += _sweep_table(s["runs"])
    lines += ["", "first job: from the command's start to the first job's (its job.json); cores busy: CPU "
              "time of the sweep's processes over its wall time; job: a job's own wall time (from its files); jobs "
              "in flight: how many ran at once on average."]
    lines += ["", f"speed-up 2 vs 1 workers: {s['speedup']:.2f} (fastest of {s['repeats']} runs each: "
              f"{s['best_s']['1']:.2f} s and {s['best_s']['2']:.2f} s); {s['speedup_median']:.2f} from the medians; "
              f"{s['speedup_of_the_jobs']:.2f} for the jobs' span (from the first job's start to the last one's end: "
              "without the sweep's start-up, its check of the configs, the workers' warm-up and the exit)", ""]
    if s.get("joblib"):
        j = s["joblib"]
        lines += ["The same sweep through Hydra's joblib launcher, for comparison:", "", f"`python {j['command']}`",
                  ""] + _sweep_table(j["runs"]) + ["", f"speed-up 2 vs 1 workers through joblib: {j['speedup']:.2f}", ""]
    b = result["benchmark"]
    if b is not None:
        lines += [f"## The benchmark: {b['jobs']} jobs, once", "", f"`{b['command']}`", "",
                  f"- wall time {b['seconds']:.1f} s, the first job started after {b['first_job_s']:.1f} s; "
                  f"{b['jobs_failed']} failed jobs",
                  f"- CPU {b['cpu_s']:.1f} s ({b['cores_used']:.2f} cores busy), load average before "
                  f"{b['load_before']:.2f}; a job {b['mean_job_s']:.3f} s, {b['jobs_in_flight']:.2f} in flight", ""]
    if s["overhead"]:
        o = s["overhead"]
        lines += [
            "Where the time goes (the target is missed):", "",
            f"- start-up, a sweep of one job: {o['sweep_of_one_job_s']['1']:.2f} s wall, "
            f"{o['sweep_of_one_job_cpu_s']['1']:.2f} s CPU with 1 worker; {o['sweep_of_one_job_s']['2']:.2f} s wall, "
            f"{o['sweep_of_one_job_cpu_s']['2']:.2f} s CPU with 2 (a sweep of one job starts one worker whatever "
            f"n_jobs). Python starts in {o['python_start_s']:.2f} s, import research.run "
            f"takes {o['import_research_run_s']:.2f} s, and the first logged job imports rerun: "
            f"{o['import_rerun_s']:.2f} s",
            f"- each further job: {o['per_job_s']['1']:.3f} s wall, {o['per_job_cpu_s']['1']:.3f} s CPU with 1 "
            f"worker; {o['per_job_s']['2']:.3f} s wall, {o['per_job_cpu_s']['2']:.3f} s CPU with 2 "
            "(two free cores would halve the wall time; with 2 the second worker's warm-up is spread over the "
            "jobs, against one warm-up in the sweep of one job)",
            f"- the same job in this process: compose {o['in_process']['compose_logged_cpu_s']:.3f} s CPU, run "
            f"{o['in_process']['run_logged_cpu_s']:.3f} s CPU logged "
            f"({o['in_process']['run_unlogged_cpu_s']:.3f} s unlogged)",
            f"- CPU per job beyond compose + run, 1 worker (Hydra's job set-up, the launcher): "
            f"{o['per_job_overhead_cpu_s']:.3f} s",
            f"- speed-up these CPU costs allow on two free cores: {o['ideal_speedup']:.2f}", "",
        ]

    p = result.get("profile")
    if p:
        kind = "moving" if p["moving"] else "static"
        lines += [f"## Profile of the slowest step: {p['planner']} ({p['mode']} mode), N={p['n']} {kind}, "
                  f"{p['calls']} calls", "", f"{p['total_s'] / p['calls'] * 1e3:.1f} ms and "
                  f"{p['function_calls_per_step']:.0f} Python-level function calls per step under the profiler.", "",
                  "| function | calls | own time [s] | share | cumulative [s] |",
                  "|---|---|---|---|---|"]
        for t in p["top"]:
            lines.append(f"| `{t['function']}` | {t['calls']} | {t['tottime_s']:.3f} | {t['share']:.0%} | "
                         f"{t['cumtime_s']:.3f} |")
        lines.append("")

    e = result["long_episode"]
    lines += [f"## Long episode: {e['steps']} steps among {e['obstacles']} static discs, {e['planner']}, fully logged",
              "", f"- outcome {e['outcome']}, {e['seconds']:.1f} s",
              f"- peak RSS {e['peak_rss_kib'] / 1024:.0f} MiB, .rrd {e['rrd_bytes'] / 2**20:.1f} MiB", ""]
    f = result["first_run"]
    said = (f"said it compiles after {f['says_compiling_at_s']:.1f} s" if f["says_compiling"]
            else "**never said it compiles**")
    lines += [f"## First run of a fresh clone: `{f['command']}`", "",
              f"- in a {f['copy']}" + (f" ({f['commit']})" if f["commit"] else "") +
              f", with {f['python']} environment and an empty numba cache: "
              f"{f['cold_s']:.1f} s; {said}; the numba cache it wrote: {f['cache_bytes'] / 2**20:.1f} MiB",
              f"- the second run, loading that cache: {f['warm_s']:.2f} s"]
    if not f["compiled_the_copy"]:
        lines.append("- **the cache holds no kernels of the copy: the runs imported another tree's package**")
    lines.append("")
    return "\n".join(lines)


# --------------------------------------------------------------------------
# main
# --------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m research.bench", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true",
                        help="N up to 1000, short timing budgets, a 10-job sweep, no 800-job benchmark and a "
                             "short long episode")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"the JSON report (default {DEFAULT_OUT})")
    parser.add_argument("--repeats", type=int, default=None,
                        help="most calls per timed step (default 2000, quick 50); fewer when one call is slow")
    parser.add_argument("--budget", type=float, default=None,
                        help="[s] timing budget per planner, size and kind (default 1.0, quick 0.02)")
    parser.add_argument("--log-repeats", type=int, default=None, help="logged episodes per planner (default 7, quick 1)")
    parser.add_argument("--sweep-seeds", type=int, default=None,
                        help=f"seeds of the throughput sweep; jobs = 8 planners (quick 2) x 5 families x seeds "
                             f"(default {SWEEP_SEEDS}, quick {QUICK_SWEEP_SEEDS})")
    parser.add_argument("--sweep-repeats", type=int, default=None,
                        help=f"runs of the sweep per worker count, interleaved (default {SWEEP_REPEATS}, quick 1)")
    parser.add_argument("--joblib", action="store_true",
                        help="also run the sweep once per worker count through Hydra's joblib launcher")
    parser.add_argument("--long-steps", type=int, default=None, help="steps of the long episode (default 100000, quick 200)")
    parser.add_argument("--seed", type=int, default=0, help="the scenes' seed")
    parser.add_argument("--reset-limit", type=float, default=None,
                        help="[s] skip a size whose planner reset would take longer (default 120, quick 5)")
    parser.add_argument("--profile", action="store_true",
                        help="also cProfile the slowest planner step (the top functions by own time)")
    parser.add_argument("--python", default=sys.executable,
                        help="the interpreter of the first and the warm run (default this one); one installed "
                             "as the README says times what a newcomer runs")
    parser.add_argument("--long-child", nargs=2, metavar=("STEPS", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.long_child:
        return long_child(int(args.long_child[0]), Path(args.long_child[1]))

    quick = args.quick
    sizes = QUICK_SIZES if quick else SIZES
    hi = args.repeats or (50 if quick else 2000)
    lo = min(hi, 3 if quick else 20)
    budget = args.budget if args.budget is not None else (0.02 if quick else 1.0)
    log_repeats = args.log_repeats or (1 if quick else 7)
    sweep_seeds = args.sweep_seeds or (QUICK_SWEEP_SEEDS if quick else SWEEP_SEEDS)
    sweep_planners = QUICK_SWEEP_PLANNERS if quick else ()
    sweep_repeats = args.sweep_repeats or (1 if quick else SWEEP_REPEATS)
    long_steps = args.long_steps or (200 if quick else 100_000)
    reset_limit = args.reset_limit if args.reset_limit is not None else (5.0 if quick else 120.0)
    started = time.perf_counter()

    def progress(text: str) -> None:
        print(f"[{time.perf_counter() - started:6.1f} s] {text}", file=sys.stderr, flush=True)


    register_configs()
    result: dict = {
        "machine": machine(),
        "options": {"quick": quick, "sizes": list(sizes), "max_repeats": hi, "min_repeats": lo,
                    "budget_s": budget, "log_repeats": log_repeats, "sweep_seeds": sweep_seeds,
                    "sweep_planners": list(sweep_planners), "sweep_repeats": sweep_repeats, "joblib": args.joblib,
                    "long_steps": long_steps, "reset_limit_s": reset_limit, "seed": args.seed, "scenes": "research.bench.scenes"},
    }
    with tempfile.TemporaryDirectory(prefix="bench_") as tmp, \
            initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        tmp = Path(tmp)
        progress("6. the first run of a fresh clone (first: it compiles on a machine that has nothing else to do)")
        result["first_run"] = first_run(tmp, progress, args.python)
        progress("1-2. planner steps and the ORCA reference: set-up")
        cells, result["skipped"], result["skipped_cells"] = step_cells(
            sizes, budget, lo, hi, args.seed, reset_limit, progress)
        reference = orca_cells(sizes, budget, lo, hi, args.seed)
        progress(f"1-2. timing {len(cells) + len(reference)} cells, {BLOCKS} interleaved passes")
        time_cells(cells + reference, BLOCKS, progress)
        result["step_cost"] = [c.timed_row() for c in cells]
        result["orca_reference"] = [c.timed_row() for c in reference]
        result["growth"] = growth_ratios(cells, log=progress)
        del cells, reference
        if args.profile:
            slowest = max(result["step_cost"], key=lambda r: r["median_us"])
            progress(f"   profiling {slowest['planner']} ({slowest['mode']}), N={slowest['n']}")
            calls = max(3, min(200, int(2e6 / slowest["median_us"])))
            result["profile"] = profile_step(slowest, args.seed, calls)
        targets = step_targets(result["step_cost"], result["orca_reference"], result["growth"])
        progress("3. logging cost")
        result["logging"] = logging_cost(log_repeats, tmp)
        targets += [target("logged / unlogged episode", r["planner"], r["ratio"]) for r in result["logging"]]
        progress("4. sweep throughput")
        result["sweep"] = sweep_throughput(sweep_seeds, sweep_planners, tmp, diagnose=not quick,
                                           repeats=sweep_repeats, joblib=args.joblib, log=progress)
        targets.append(target("sweep speed-up, 2 vs 1 workers", f"{result['sweep']['jobs']} jobs",
                              result["sweep"]["speedup"]))
        result["benchmark"] = None
        if not quick:
            progress("5. the 800-job benchmark")
            result["benchmark"] = benchmark_sweep(tmp)
            targets += benchmark_targets(result["benchmark"])
        targets += first_run_targets(result["first_run"])
        progress("7. long episode")
        result["long_episode"] = long_episode(long_steps, tmp)
        targets.append(target("peak RSS of the long episode [MiB]", f"{long_steps} steps",
                              result["long_episode"]["peak_rss_kib"] / 1024))
        result["targets"] = targets
    print(render(result))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(args.out, result)
    progress(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
