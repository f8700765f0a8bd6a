"""The Hydra entry point: ``python -m research.run [overrides]``.

A thin ``@hydra.main`` that turns the composed config into typed objects once
and calls ``run``, a plain function tests can call directly. Each run directory
is self-contained: config.yaml, episode.rrd, metrics.json.
"""

from __future__ import annotations

import logging
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from research.config import ConfigError, RunConfig, register_configs, to_run_config, to_yaml

# The planners, the simulation and the metrics are imported where they are
# used: a sweep's launching process only composes configs (its workers import
# them in ``warm_up``, in parallel), and ``--help`` or a config error answers
# without them.
register_configs()
log = logging.getLogger(__name__)


def warn_about(scenario) -> None:
    """Allowed but worth a word: VO's guarantee assumes the robot can outrun."""
    speeds = np.hypot(*scenario.obstacle_velocities.T) if scenario.n_obstacles else np.zeros(0)
    fast = np.flatnonzero(speeds > scenario.max_speed)
    if fast.size:
        log.warning(
            "obstacle(s) %s move faster than the robot's max_speed %.3g m/s (up to %.3g m/s): "
            "VO safety is not guaranteed", fast.tolist(), scenario.max_speed, float(speeds.max()),
        )


def run(cfg: RunConfig, out_dir: Path, config_yaml: str) -> dict:
    """Simulate one episode, write its log and metrics into ``out_dir``, and
    return the metrics. Nothing is written that looks like a result unless the
    episode finished: files are written under temporary names and renamed."""
    from research.episode.rundir import claim
    from research.episode.simulate import check_time_step, step_count
    from research.planners import build_planner
    from research.world.scenario import build_scenario

    if cfg.family is not None:
        from research.world.families import generate

        scenario_cfg = generate(cfg.family, cfg.seed)
    else:
        scenario_cfg = cfg.scenario
    scenario = build_scenario(scenario_cfg)
    planner = build_planner(cfg.planner, cfg.gains)
    # refuse an impossible step count or a tunnelling dt before writing anything
    step_count(scenario, cfg.sim)
    check_time_step(scenario, cfg.sim)
    warn_about(scenario)
    compile_kernels(cfg.planner.name, cfg.log.enabled)  # after the checks: bad input answers at once
    with claim(Path(out_dir), cfg.overwrite, cfg.log.filename) as out_dir:
        return _run_claimed(cfg, scenario_cfg, scenario, planner, out_dir, config_yaml)


def _run_claimed(cfg: RunConfig, scenario_cfg, scenario, planner, out_dir: Path, config_yaml: str) -> dict:
    """``run`` once the run directory is this run's alone."""
    from research.episode.metrics import episode_metrics, path_bound, write_json_atomic, write_text_atomic
    from research.episode.simulate import simulate

    rng = np.random.default_rng(cfg.seed)
    bound = path_bound(scenario)
    if bound.length is None:
        log.warning("%s: no physical-limit bound (%s); path_length_ratio and time_ratio will be null",
                    scenario.name, bound.reason)

    recorder = None
    try:
        if cfg.log.enabled:
            from research.log.writer import Recorder

            # inside the try: an interrupt right after the log file appears
            # still removes it (the Recorder cleans up if it is interrupted
            # while it starts the file)
            recorder = Recorder.for_run(
                out_dir / cfg.log.filename,
                scenario=scenario,
                planner=planner,
                seed=cfg.seed,
                dt=cfg.sim.dt,
                config_yaml=config_yaml,
                scenario_yaml=to_yaml(scenario_cfg),
                chunk_steps=cfg.log.chunk_steps,
                bound=bound,
            )
        episode = simulate(scenario, planner, cfg.sim, rng, seed=cfg.seed, sink=recorder)
    except BaseException:
        if recorder is not None:
            recorder.abort()
        raise
    if episode.collision is not None:
        log.warning("%s/%s seed %d: %s", planner.name, scenario.name, cfg.seed, episode.collision[2])
    metrics = episode_metrics(episode, bound, scenario.max_speed)
    write_text_atomic(out_dir / "config.yaml", config_yaml)
    write_json_atomic(out_dir / "metrics.json", metrics)
    return metrics


# The compiled kernels (numba, ``cache=True``) live in research/maths. Each
# planner's episode calls a few of them (its parts, named by the modules'
# ``warm_up``); they are compiled when first called, which on a fresh
# checkout takes seconds to tens of seconds. ``compile_kernels`` calls them
# first, says so when that takes longer than a second, and compiles them in
# two processes at once: (this process first, a child meanwhile, this
# process once the child is done). The MV decision is split for that:
# "mv_pieces" here, "mv_fallback" in the child, then "mv" compiles its own
# body and loads the rest.
VO, PF = "velocity_obstacles", "potential_fields"
_MV = (((VO, "mv_pieces"),), ((VO, "mv_fallback"),), ((VO, "mv"),))
KERNELS: dict[str, tuple[tuple, tuple, tuple]] = {
    "apf": ((), ((PF, "field"),), ()),
    "iapf": ((), ((PF, "field"),), ()),
    "iapf_sa": ((), ((PF, "field"), (PF, "forces")), ()),
    "iapf_mvvo": (_MV[0], _MV[1] + ((VO, "union"), (PF, "field")), _MV[2]),
    "vo_mv": (_MV[0], _MV[1] + ((VO, "union"),), _MV[2]),
    "vo_tg": (((VO, "tg"),), ((VO, "union"),), ()),
    "dwa": ((), ((VO, "samples"), (VO, "entry_times")), ()),
}
# what the log draws, compiled when logging is on
LOGGED = {"iapf_mvvo": ((VO, "picture"),), "vo_mv": ((VO, "picture"),), "vo_tg": ((VO, "picture"),),
          "dwa": ((VO, "cone_edges"),)}
# a sweep's workers do not know their jobs' planners yet: everything
EVERYTHING = (((VO, "mv_pieces"), (VO, "tg")),
              ((VO, "mv_fallback"), (VO, "picture"), (VO, "union"), (VO, "ttc"), (VO, "cone_edges"), (VO, "samples"),
               (VO, "entry_times"), (PF, "field"), (PF, "forces")),
              ((VO, "mv"),))
# [s] what one part takes to compile on one core, about: the message's
# estimate (``python -m research.bench``'s compile section measures the whole)
COMPILE_S = {"mv_pieces": 20, "mv_fallback": 6, "mv": 4, "tg": 8, "picture": 5}
COMPILE_S_OTHER = 1  # [s] each part not listed
ANNOUNCE_AFTER = 1.0  # [s] a warm-up that loads from the cache is done by then


def kernel_plan(planner: str | None, logging_on: bool = True) -> tuple[tuple, tuple, tuple]:
    """(here first, in a child meanwhile, here last): the (module, part)
    pairs to compile for ``planner``'s episodes, all of them for None."""
    if planner is None:
        return EVERYTHING
    first, side, last = KERNELS.get(planner, ((), (), ()))
    return first, side + (LOGGED.get(planner, ()) if logging_on else ()), last


def compile_parts(parts) -> None:
    """Call each (module, part) of research.maths: numba compiles it, or
    loads it from its on-disk cache."""
    import importlib

    for module, part in parts:
        importlib.import_module(f"research.maths.{module}").warm_up((part,))


def _estimate_s(plan) -> int:
    first, side, last = plan
    cost = [sum(COMPILE_S.get(part, COMPILE_S_OTHER) for _, part in parts) for parts in plan]
    return round(max(cost[0], cost[1]) + cost[2])


def _compile_child(parts) -> subprocess.Popen:
    """A child Python process that compiles ``parts`` into numba's on-disk
    cache (the same cache: it inherits the environment)."""
    root = str(Path(__file__).resolve().parent.parent)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")])))
    code = f"from research.run import compile_parts; compile_parts({list(parts)!r})"
    # run from the package's root: ``-c`` puts the working directory first on sys.path
    return subprocess.Popen([sys.executable, "-c", code], cwd=root, env=env, stdin=subprocess.DEVNULL)


# plans found compiled in this process: a sweep's later jobs skip them
# (a plain dict, not functools.cache: joblib and Ray pickle ``main`` by value
# with what it refers to, and a cache wrapper would be looked up by name)
_COMPILED: dict[tuple, bool] = {}


def compile_kernels(planner: str | None = None, logging_on: bool = True) -> None:
    """Call the kernels ``planner``'s episodes need (all for None) before
    the episode: loaded from numba's cache in well under a second, or, on a
    fresh checkout or after an edit, compiled. When that has not finished
    within ANNOUNCE_AFTER it prints one line saying so, and a child process
    compiles the plan's second part meanwhile. Processes that start together
    (a sweep's workers) take turns through a lock: the first compiles, the
    others then load its cache."""
    import fcntl
    import hashlib
    import tempfile
    import threading

    plan = kernel_plan(planner, logging_on)
    if _COMPILED.get(plan) or not any(plan):
        return
    first, side, last = plan
    maths = Path(__file__).resolve().parent / "maths"
    lock = Path(tempfile.gettempdir()) / f"research-numba-{hashlib.sha1(str(maths).encode()).hexdigest()[:12]}.lock"
    child: list[subprocess.Popen] = []
    in_first = threading.Event()

    def announce() -> None:
        print(f"compiling the numba kernels of {planner or 'every planner'} once (about {_estimate_s(plan)} s; "
              f"later runs load them from the cache)", file=sys.stderr, flush=True)
        if in_first.is_set() and side:
            child.append(_compile_child(side))

    with open(lock, "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        timer = threading.Timer(ANNOUNCE_AFTER, announce)
        timer.daemon = True
        in_first.set()
        timer.start()
        try:
            compile_parts(first)
            in_first.clear()
            if child:
                child[0].wait()  # its parts are in the cache now (or, if it failed, compiled below)
            compile_parts(last + side)
        finally:
            timer.cancel()
            for proc in child:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
    _COMPILED[plan] = True


def warm_up() -> None:
    """Load what a job would otherwise load in its first episode: rerun
    (``research.log.writer``) and every numba-compiled kernel from its
    on-disk cache (compiled first on a fresh checkout: ``compile_kernels``).
    ``hydra/launcher=local`` names it as the launcher's ``warm_up``: each
    worker runs it as it starts, while the launching process still checks
    the sweep's configs."""
    compile_kernels()
    import research.episode.metrics  # noqa: F401  (what ``run`` imports)
    import research.episode.simulate  # noqa: F401
    import research.log.writer  # noqa: F401  (imports rerun)
    import research.planners  # noqa: F401
    import research.world.families  # noqa: F401
    import research.world.scenario  # noqa: F401


def summary_line(m: dict) -> str:
    t = f"{m['time_to_goal']:.2f} s" if m["time_to_goal"] is not None else f"(ran {m['sim_time']:.2f} s)"
    clear = "n/a" if m["min_clearance"] is None else f"{m['min_clearance']:.3f} m"
    ratio = "" if m.get("path_length_ratio") is None else f" ({m['path_length_ratio']:.2f} x the shortest)"
    return (
        f"{m['planner']} on {m['scenario']} (seed {m['seed']}): {m['outcome']}, time {t}, "
        f"path {m['path_length']:.2f} m{ratio}, min clearance {clear}, mode switches {m['mode_switches']}"
    )


def remove_if_only_hydra(out_dir: Path) -> None:
    """Remove the job directory Hydra made for a rejected run when it holds
    nothing but what Hydra wrote as the job started (``.hydra/``, the job's
    log) and the run's lock: a rejected run leaves no directory that looks
    like a run. A directory given as ``output_dir`` is the user's: kept."""
    from research.episode.rundir import LOCK

    hydra_files = {".hydra", f"{HydraConfig.get().job.name}.log", LOCK}
    if out_dir.is_dir() and {p.name for p in out_dir.iterdir()} <= hydra_files:
        shutil.rmtree(out_dir, ignore_errors=True)


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    out_dir = Path(cfg.output_dir) if cfg.output_dir else Path(HydraConfig.get().runtime.output_dir)
    # output_dir is where, not what: leave it out of the logged config so the
    # same config and seed give the same log wherever it is written
    logged = cfg.copy()
    logged.output_dir = None
    try:
        typed = to_run_config(cfg)
        metrics = run(typed, out_dir, OmegaConf.to_yaml(logged, resolve=True))
    except ConfigError as err:
        if os.environ.get("HYDRA_FULL_ERROR") == "1" or HydraConfig.get().mode == RunMode.MULTIRUN:
            # in a sweep, a failed job is Hydra's to record (the sweep goes
            # on, the progress callback and the aggregation name it)
            raise
        # bad input: one line naming the field, no traceback, nothing written
        from research.episode.rundir import RunDirInUse

        if not isinstance(err, RunDirInUse):  # that directory is another run's
            remove_if_only_hydra(Path(HydraConfig.get().runtime.output_dir))
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    print(summary_line(metrics))
    if typed.log.enabled:
        log = out_dir / typed.log.filename
        viewer = Path(sys.executable).parent / "rerun"  # the viewer installed next to this Python
        viewer_cmd = shlex.quote(os.path.relpath(viewer)) if viewer.exists() else "rerun"
        print(f"log: {log}\nopen it with: {viewer_cmd} {shlex.quote(os.path.relpath(log))}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
