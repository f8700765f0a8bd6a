"""The Hydra entry point: ``python -m research.run [overrides]``.

A thin ``@hydra.main`` that turns the composed config into typed objects once
and calls ``run``, a plain function tests can call directly. Each run directory
is self-contained: config.yaml, episode.rrd, metrics.json.
"""

from __future__ import annotations

import logging
import os
import shlex
import sys
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from research.config import ConfigError, RunConfig, register_configs, to_run_config, to_yaml
from research.episode.metrics import episode_metrics, path_bound, write_json_atomic, write_text_atomic
from research.planners import build_planner
from research.world.scenario import build_scenario
from research.episode.simulate import check_time_step, simulate, step_count
from research.sweep import compose as sweep_compose
from research.sweep import validation as sweep_validation

# A sweep checks a covering subset of its jobs up front, not every job (see
# research/sweep/validation.py), and a job's config is composed from the
# merge of its group choices kept in the process (research/sweep/compose.py):
# 0.09 s of composing a job becomes 0.01 s.
sweep_validation.install()
sweep_compose.install()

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
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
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


def warm_up() -> None:
    """Load what a job would otherwise load in its first episode: rerun
    (``research.log.writer``) and the numba-compiled planner code from its
    on-disk cache (compiled on a fresh checkout). ``hydra/launcher=local``
    names it as the launcher's ``warm_up``: each worker runs it as it
    starts, while the launching process still checks the sweep's configs."""
    import research.log.writer  # noqa: F401  (imports rerun)

    try:
        from research.maths import fields_kernel as apf_compiled
    except ImportError:  # no numba: every planner runs on numpy
        return
    apf_compiled.warm_up()


def summary_line(m: dict) -> str:
    t = f"{m['time_to_goal']:.2f} s" if m["time_to_goal"] is not None else f"(ran {m['sim_time']:.2f} s)"
    clear = "n/a" if m["min_clearance"] is None else f"{m['min_clearance']:.3f} m"
    ratio = "" if m.get("path_length_ratio") is None else f" ({m['path_length_ratio']:.2f} x the shortest)"
    return (
        f"{m['planner']} on {m['scenario']} (seed {m['seed']}): {m['outcome']}, time {t}, "
        f"path {m['path_length']:.2f} m{ratio}, min clearance {clear}, mode switches {m['mode_switches']}"
    )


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
