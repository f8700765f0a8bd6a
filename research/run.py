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

from research.config import ConfigError, RunConfig, full_error, register_configs, to_run_config, to_yaml

# The planners, the simulation and the metrics are imported where they are
# used: a sweep's launching process only composes configs (its workers import
# them in ``warm_up``, in parallel), and ``--help`` or a config error answers
# without them.
register_configs()
log = logging.getLogger(__name__)


def warn_about(scenario) -> None:
    """Allowed but worth a word: VO's guarantee assumes the robot can outrun."""
    speeds = np.hypot(*scenario.obstacle_velocities.T) if scenario.n_obstacles else np.zeros(0)
    for agent in scenario.agents:  # an agent may walk at up to its max_speed
        speeds[agent.index] = max(speeds[agent.index], agent.max_speed)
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
    return run_episode(cfg, out_dir, config_yaml)[0]


def run_episode(cfg: RunConfig, out_dir: Path, config_yaml: str):
    """``run``, returning the ``research.episode.simulate.Episode`` too: what
    the summary line tells beyond the metrics (the collision's obstacle, the
    distance left to the goal)."""
    from research.episode.rundir import claim
    from research.episode.simulate import check_robot, check_time_step, step_count
    from research.planners import build_planner
    from research.world.scenario import build_scenario

    if cfg.family is not None:
        from research.world.families import generate

        scenario_cfg = generate(cfg.family, cfg.seed)
    else:
        scenario_cfg = cfg.scenario
    scenario = build_scenario(scenario_cfg)
    planner = build_planner(cfg.planner, cfg.gains)
    team = team_planners(scenario, cfg)
    # refuse an impossible step count or a tunnelling dt before writing anything
    step_count(scenario, cfg.sim)
    check_time_step(scenario, cfg.sim)
    check_robot(scenario, cfg.robot, cfg.sensing)
    if scenario.agents:
        from research.world.agents import check_params, import_rvo

        check_params(cfg.agents, cfg.sim.dt)
        if any(a.behaviour == "orca" for a in scenario.agents):
            import_rvo()  # the install hint now, not once the run has started
    warn_about(scenario)
    for name in dict.fromkeys(p.name for p in (planner, *team)):  # after the checks: bad input answers at once
        compile_kernels(name, cfg.log.enabled)
    with claim(Path(out_dir), cfg.overwrite, cfg.log.filename) as out_dir:
        return _run_claimed(cfg, scenario_cfg, scenario, planner, team, out_dir, config_yaml)


def team_planners(scenario, cfg: RunConfig) -> tuple:
    """The planners of robots 1, 2, ... of ``scenario``: the run's planner
    (its config and gains as composed), or, for a robot that names one
    (``scenario.robots[i].planner``), that planner with its default config
    and its own gains file, composed by Hydra from conf/ as
    ``planner=NAME`` would compose it."""
    from research.planners import REGISTRY, build_planner

    team = []
    for i, robot in enumerate(scenario.robots):
        if robot.planner is None:
            team.append(build_planner(cfg.planner, cfg.gains))
            continue
        if robot.planner not in REGISTRY:
            raise ConfigError(f"scenario.robots[{i}].planner must be one of {', '.join(sorted(REGISTRY))}, "
                              f"got {robot.planner!r}")
        team.append(build_planner(*_default_planner(robot.planner)))
    return tuple(team)


_DEFAULT_PLANNERS: dict[str, tuple] = {}


def _default_planner(name: str) -> tuple:
    """(planner config, gains) of ``planner=NAME`` with nothing else
    overridden, composed once per process through Hydra's compose API."""
    if name not in _DEFAULT_PLANNERS:
        from hydra import compose, initialize_config_dir
        from hydra.core.global_hydra import GlobalHydra

        overrides = [f"planner={name}"]
        if GlobalHydra.instance().is_initialized():  # inside research.run's own @hydra.main
            composed = compose(config_name="config", overrides=overrides)
        else:
            conf = Path(__file__).resolve().parent.parent / "conf"
            with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
                composed = compose(config_name="config", overrides=overrides)
        typed = to_run_config(composed)
        _DEFAULT_PLANNERS[name] = (typed.planner, typed.gains)
    return _DEFAULT_PLANNERS[name]


def _run_claimed(cfg: RunConfig, scenario_cfg, scenario, planner, team, out_dir: Path, config_yaml: str):
    """``run`` once the run directory is this run's alone. It records its
    job first (job.json: research.episode.rundir), and last, once its log has
    been read back and agrees with the episode, metrics.json with the
    fingerprint of the log, the config and itself
    (research.episode.completeness): a run is complete only with all three."""
    import time

    from research.episode.completeness import fingerprint, text_sha256
    from research.episode.metrics import path_bound, run_metrics, write_json_atomic, write_text_atomic
    from research.episode.rundir import record_job
    from research.episode.simulate import simulate

    job = {"num": None, "overrides": None, "sweep_dir": None, "choices": None, "planner": planner.name,
           "scenario": scenario.name, "seed": cfg.seed, "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
           "pid": os.getpid(), "config_sha256": text_sha256(config_yaml)}
    if HydraConfig.initialized():
        hydra_cfg = HydraConfig.get()
        job["overrides"] = list(hydra_cfg.overrides.task)
        job["choices"] = {k: v for k, v in hydra_cfg.runtime.choices.items() if not k.startswith("hydra/")}
        if hydra_cfg.mode == RunMode.MULTIRUN:
            job["num"], job["sweep_dir"] = int(hydra_cfg.job.num), os.path.abspath(str(hydra_cfg.sweep.dir))
    record_job(out_dir, job)
    rng = np.random.default_rng(cfg.seed)
    bounds = [path_bound(scenario.for_robot(i), cfg.sim.path_bound_max_edges) for i in range(scenario.n_robots)]
    bound = bounds[0]
    for i, b in enumerate(bounds):
        if b.length is None:
            who = "" if i == 0 else f" robot {i}"
            log.warning("%s%s: no physical-limit bound (%s); path_length_ratio and time_ratio will be null",
                        scenario.name, who, b.reason)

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
                metrics=cfg.metrics,
                kinematics=cfg.robot,
                sensing=cfg.sensing,
                **({"team": team, "team_bounds": tuple(bounds[1:])} if team else {}),
            )
        episode = simulate(scenario, planner, cfg.sim, rng, seed=cfg.seed, sink=recorder,
                           kinematics=cfg.robot, sensing=cfg.sensing, agents=cfg.agents, team=team)
    except BaseException:
        if recorder is not None:
            recorder.abort()
        elif cfg.log.enabled:
            # a Ctrl-C can land as the Recorder is handed back, once its file
            # exists and before ``recorder`` is bound (CPython checks for
            # signals as a call returns): the run directory is this run's
            from research.log.writer import partial_path

            partial_path(out_dir / cfg.log.filename).unlink(missing_ok=True)
        raise
    for i, ep in enumerate((episode, *episode.team)):
        if ep.collision is not None:
            who = "" if i == 0 else f" robot {i}"
            log.warning("%s/%s seed %d%s: %s", ep.planner, scenario.name, cfg.seed, who, ep.collision[2])
    metrics = run_metrics(episode, scenario, bounds, cfg.metrics)
    log_path = out_dir / cfg.log.filename if cfg.log.enabled else None
    if log_path is not None:
        from research.log.status import verify_log

        verify_log(log_path, metrics)  # a disk that filled under rerun's writer leaves a short log
    write_text_atomic(out_dir / "config.yaml", config_yaml)
    write_json_atomic(out_dir / "metrics.json", {**metrics, **fingerprint(log_path, config_yaml, metrics)})
    return metrics, episode


# The compiled kernels (numba, ``cache=True``) live in research/maths. Each
# planner's episode calls a few of them (its parts, named by the modules'
# ``warm_up``); they are compiled when first called, which on a fresh
# checkout takes seconds to tens of seconds. ``compile_kernels`` calls them
# first, says so when that takes longer than a second, and compiles them in
# two processes at once: (this process first, a child meanwhile, then this
# process the child's parts from the end until the child is done, then the
# last). The MV decision is split for that:
# "mv_geometry" here, "mv_wedge" and "mv_fallback" in the child (the two
# halves take about as long), then "mv" compiles its own body and loads the rest.
VO, PF = "velocity_obstacles", "potential_fields"
_MV = (((VO, "mv_geometry"),), ((VO, "mv_wedge"), (VO, "mv_fallback")), ((VO, "mv"),))
KERNELS: dict[str, tuple[tuple, tuple, tuple]] = {
    "apf": ((), ((PF, "field"),), ()),
    "iapf": ((), ((PF, "field"),), ()),
    "iapf_sa": ((), ((PF, "field"), (PF, "forces")), ()),
    "iapf_mvvo": (_MV[0], _MV[1] + ((VO, "union"), (PF, "field")), _MV[2]),
    "iapf_mvvo_plus": (_MV[0], _MV[1] + ((VO, "tg"), (VO, "goal_ray"), (VO, "ttc"), (PF, "field")), _MV[2]),
    "vo_mv": (_MV[0], _MV[1] + ((VO, "union"),), _MV[2]),
    "vo_tg": (((VO, "tg"),), ((VO, "union"),), ()),
    "dwa": ((), ((VO, "samples"), (VO, "entry_times")), ()),
}
# what the log draws, compiled when logging is on
LOGGED = {"iapf_mvvo": ((VO, "picture"),), "iapf_mvvo_plus": ((VO, "picture"),), "vo_mv": ((VO, "picture"),), "vo_tg": ((VO, "picture"),),
          "dwa": ((VO, "cone_edges"),)}
# what every episode's metrics call (min_ttc), whatever the planner
METRICS = ((VO, "entry_times"),)
# a sweep's workers do not know their jobs' planners yet: everything
EVERYTHING = (((VO, "mv_geometry"), (VO, "tg")),
              ((VO, "mv_wedge"), (VO, "mv_fallback"), (VO, "picture"), (VO, "union"), (VO, "ttc"), (VO, "goal_ray"),
               (VO, "cone_edges"), (VO, "samples"),
               (VO, "entry_times"), (PF, "field"), (PF, "forces")),
              ((VO, "mv"),))
# [s] what one part takes to compile on one core, about: the message's
# estimate (``python -m research.bench``'s compile section measures the whole);
# the first VO part compiles the typed helpers too (velocity_obstacles._typed)
COMPILE_S = {"mv_geometry": 20, "mv_wedge": 7, "mv_fallback": 4, "mv": 4, "tg": 8, "picture": 2}
COMPILE_S_OTHER = 1  # [s] each part not listed
ANNOUNCE_AFTER = 1.0  # [s] of compiling before the line: what a user notices as a pause


def kernel_plan(planner: str | None, logging_on: bool = True) -> tuple[tuple, tuple, tuple]:
    """(here first, in a child meanwhile, here last): the (module, part)
    pairs to compile for ``planner``'s episodes, all of them for None."""
    if planner is None:
        return EVERYTHING
    first, side, last = KERNELS.get(planner, ((), (), ()))
    side = side + tuple(p for p in METRICS if p not in side)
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
    the episode: loaded from numba's cache in about a second, or, on a fresh
    checkout or after an edit, compiled. Once numba has been compiling for
    ANNOUNCE_AFTER it prints one line saying so (numba's "numba:compile"
    event tells a compile from a cache load, however slow the load), and a
    child process compiles the plan's second part meanwhile. Processes that
    start together (a sweep's workers) take turns through a lock: the first
    compiles, the others then load its cache."""
    import fcntl
    import hashlib
    import tempfile
    import threading
    import time

    from numba.core import event

    plan = kernel_plan(planner, logging_on)
    if _COMPILED.get(plan) or not any(plan):
        return
    first, side, last = plan
    maths = Path(__file__).resolve().parent / "maths"
    lock = Path(tempfile.gettempdir()) / f"research-numba-{hashlib.sha1(str(maths).encode()).hexdigest()[:12]}.lock"
    child: list[subprocess.Popen] = []
    done, guard = threading.Event(), threading.Lock()
    state = {"compiling": False, "announced": False, "in_first": True, "started": time.monotonic()}

    def announce() -> None:
        """The line and the child, once numba has compiled for ANNOUNCE_AFTER."""
        with guard:
            if state["announced"] or not state["compiling"] or time.monotonic() - state["started"] < ANNOUNCE_AFTER:
                return
            state["announced"] = True
            print(f"compiling the numba kernels of {planner or 'every planner'} once (about "
                  f"{_estimate_s(plan)} s; later runs load them from the cache)", file=sys.stderr, flush=True)
            if state["in_first"] and side:
                child.append(_compile_child(side))

    class Compiling(event.Listener):
        """numba compiles (a cache miss), not only loads: called in the
        compiling thread at each function's compile, which a thread waiting
        for the GIL behind the compiler could not be."""

        def on_start(self, ev) -> None:
            state["compiling"] = True
            announce()

        def on_end(self, ev) -> None:
            announce()

    def watch() -> None:  # for a single compile longer than ANNOUNCE_AFTER
        while not done.wait(0.05) and not state["announced"]:
            announce()

    compiling = Compiling()
    with open(lock, "w") as f, event.install_listener("numba:compile", compiling):
        fcntl.flock(f, fcntl.LOCK_EX)
        state["started"] = time.monotonic()  # from the lock on: waiting for another process is not compiling
        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        try:
            compile_parts(first)
            with guard:
                state["in_first"] = False
            if child:
                # the child's parts from the end while it goes on from the
                # front: whichever of the two reaches a part the other has
                # compiled loads it from the cache
                for part in reversed(side):
                    if child[0].poll() is not None:
                        break
                    compile_parts((part,))
                child[0].wait()  # its parts are in the cache now (or, if it failed, compiled below)
            compile_parts(last + side)
        finally:
            done.set()
            watcher.join()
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


# what a path_length_ratio divides by, by ``optimal_path_kind`` (research.episode.metrics.PathBound)
BOUND_NAME = {"shortest_path": "the shortest path", "straight_line": "the straight line"}


def summary_line(m: dict, *, collision: tuple[int, int, str] | None = None,
                 distance_left: float | None = None) -> str:
    """The line a run prints: what matters for its outcome (``_one_line``),
    and for a scene of several robots how many reached and how many
    robot-robot contacts there were."""
    line = _one_line(m, collision=collision, distance_left=distance_left)
    if "robots" in m:
        reached = sum(bool(r["reached"]) for r in m["robots"])
        line += (f"; robots: {reached} of {len(m['robots'])} reached, "
                 f"{m['robot_collisions']} robot-robot contact{'s' if m['robot_collisions'] != 1 else ''}")
    return line


def _one_line(m: dict, *, collision: tuple[int, int, str] | None = None,
                 distance_left: float | None = None) -> str:
    """The line a run prints: what matters for its outcome.

    reached: time, path and its ratio to the bound, named by its kind;
    collision: when, with which obstacle, the overlap (``collision``, the
    episode's (step, obstacle index, text); without it, what the metrics
    say); stuck and timeout: the time it ran and ``distance_left`` [m] to the
    goal at the last frame. Each line ends with the mode switches, after the
    min clearance for all but a collision (its overlap says more)."""
    head = f"{m['planner']} on {m['scenario']} (seed {m['seed']}): "
    path = f"path {m['path_length']:.2f} m"
    clear = "n/a" if m["min_clearance"] is None else f"{m['min_clearance']:.3f} m"
    tail = f"min clearance {clear}, mode switches {m['mode_switches']}"
    outcome = m["outcome"]
    if outcome == "reached":
        kind = m.get("optimal_path_kind")
        bound = BOUND_NAME.get(kind) or (f"the {kind.replace('_', ' ')} bound" if kind else "the bound")
        ratio = "" if m.get("path_length_ratio") is None else f" ({m['path_length_ratio']:.2f} x {bound})"
        return head + f"reached, time {m['time_to_goal']:.2f} s, {path}{ratio}, {tail}"
    if outcome == "collision":
        if collision is not None:  # "collision with obstacle 1 (radius ..) during step ..: overlap .. m, .."
            what = collision[2]
        else:
            overlap = "" if m["min_clearance"] is None else f", overlap {-m['min_clearance']:.4f} m"
            what = f"collision at {m['sim_time']:.2f} s (frame {m['collision_step']}){overlap}"
        return head + f"{what}; {path}, mode switches {m['mode_switches']}"
    left = "" if distance_left is None else f", {distance_left:.2f} m from the goal"
    return head + f"{outcome} after {m['sim_time']:.2f} s{left}, {path}, {tail}"


def remove_if_only_hydra(out_dir: Path) -> None:
    """Remove the job directory Hydra made for a rejected run when it holds
    nothing but what Hydra wrote as the job started (the job's log) and the
    run's lock and job.json: a rejected run leaves no directory that looks
    like a run. A directory given as ``output_dir`` is the user's: kept."""
    from research.episode.rundir import JOB, LOCK

    hydra_files = {f"{HydraConfig.get().job.name}.log", LOCK, JOB}
    if out_dir.is_dir() and {p.name for p in out_dir.iterdir()} <= hydra_files:
        shutil.rmtree(out_dir, ignore_errors=True)


_STARTED: list[bool] = []  # main's body has started: an OSError before it is Hydra making the run directory


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def main(cfg: DictConfig) -> None:
    _STARTED.append(True)
    out_dir = Path(cfg.output_dir) if cfg.output_dir else Path(HydraConfig.get().runtime.output_dir)
    # output_dir is where, not what: leave it out of the logged config so the
    # same config and seed give the same log wherever it is written
    logged = cfg.copy()
    logged.output_dir = None
    try:
        typed = to_run_config(cfg)
        metrics, episode = run_episode(typed, out_dir, OmegaConf.to_yaml(logged, resolve=True))
    except ConfigError as err:
        if full_error() or HydraConfig.get().mode == RunMode.MULTIRUN:
            # in a sweep, a failed job is Hydra's to record (the sweep goes
            # on, the progress callback and the aggregation name it)
            raise
        # bad input: one line naming the field, no traceback, nothing written
        from research.episode.rundir import RunDirInUse

        if not isinstance(err, RunDirInUse):  # that directory is another run's
            remove_if_only_hydra(Path(HydraConfig.get().runtime.output_dir))
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    except Exception as err:
        # the disk, not the input: a full or failing disk mid-run. The run's
        # files are what completeness calls incomplete; say so in one line
        from research.log.reader import LogError

        written = isinstance(err, (OSError, LogError)) or "File-writer thread" in str(err)
        if full_error() or HydraConfig.get().mode == RunMode.MULTIRUN or not written:
            raise
        what = getattr(err, "filename", None) or out_dir
        print(f"error: cannot write {what}: {getattr(err, 'strerror', None) or err} "
              f"(the run is incomplete; nothing in {out_dir} counts as a result)", file=sys.stderr)
        sys.exit(1)
    print(summary_line(metrics, collision=episode.collision,
                       distance_left=float(episode.distance_to_goal[-1])))
    if typed.log.enabled:
        log = out_dir / typed.log.filename
        viewer = Path(sys.executable).parent / "rerun"  # the viewer installed next to this Python
        viewer_cmd = shlex.quote(os.path.relpath(viewer)) if viewer.exists() else "rerun"
        # the viewer serves on 0.0.0.0 unless told otherwise: this one on loopback only
        print(f"log: {log}\nopen it with: {viewer_cmd} --bind 127.0.0.1 {shlex.quote(os.path.relpath(log))}")
    sys.stdout.flush()


INTERRUPTED = ("a run that finished is kept; one that was interrupted has no metrics.json and counts as "
               "incomplete (python -m research.summary DIR lists a sweep's)")


def cli() -> None:
    """``python -m research.run``: ``main`` through ``hydra_cli``."""
    hydra_cli(main, lambda: bool(_STARTED))


def hydra_cli(hydra_main, started) -> None:
    """Call a ``@hydra.main`` function with every bad input Hydra refuses
    before the task (a config file that is not YAML, an override it rejects,
    a launcher setting, a run directory it cannot make: ``started()`` still
    false) as one line and exit code 2, as the task answers a bad value;
    nothing is left behind, since Hydra makes the run directory only after
    composing. A Ctrl-C is one line too, and exit code 130 (128 + SIGINT, as
    a shell reports it). Other errors keep their traceback."""
    from research.config import USER_FULL_ERROR, one_line

    os.environ.setdefault(USER_FULL_ERROR, os.environ.get("HYDRA_FULL_ERROR", ""))
    os.environ["HYDRA_FULL_ERROR"] = "1"  # Hydra raises its errors instead of printing them
    try:
        hydra_main()
    except KeyboardInterrupt:
        if full_error():
            raise
        # Ctrl-C: each run's cleanup has run (run_episode, the launcher's
        # workers); one line instead of the traceback of wherever it landed
        print(f"interrupted: {INTERRUPTED}", file=sys.stderr)
        sys.exit(130)
    except Exception as err:
        if full_error():
            raise
        line = one_line(err)
        if line is None and isinstance(err, OSError) and not started() and err.filename:
            line = (f"cannot make the run directory {err.filename}: {err.strerror} "
                    f"(hydra.run.dir or hydra.sweep.dir names it)")
        if line is None:
            raise
        print(f"error: {line}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    cli()
