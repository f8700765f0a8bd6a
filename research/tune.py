"""Gain tuning: Hydra's Optuna sweeper on training seeds, a report on held-out seeds.

The paper tunes its gains by hand on two pictures (section 5). Here a planner's
gains are searched by Optuna's TPE sampler (Bergstra et al., "Algorithms for
Hyper-Parameter Optimization", NeurIPS 2011; Akiba et al., "Optuna", KDD 2019)
through ``hydra-optuna-sweeper``, on scenes drawn from a procedural family
(research/world/families.py), and the best gains are then set against the default
ones on seeds the search never saw.

    python -m research.tune -m experiment=tune_iapf_mvvo      # sweep + report
    python -m research.tune --report runs/tune/iapf_mvvo/random_clutter   # the report again
    python -m research.tune                                   # one gains setting on the train seeds

One Hydra job is one Optuna trial, i.e. one gains setting. It runs the planner
(``research.run.run``, logging off by default) on the family's scene of every
training seed and returns the objective, the mean over those seeds of the
per-episode cost (``episode_cost``; lower is better, the sweeper minimises):

    cost = time_to_goal / (|goal - start| / max_speed)   if the episode reached the goal,
    cost = tune.failure_cost                              otherwise (collision, stuck, timeout).

The time ratio is the episode's time over the straight-line time at full
speed: about 1 for a direct run (a little above it: the robot starts at rest),
2 for a run twice as long. A trial's directory (``<sweep dir>/<job num>/``)
holds ``trial.json`` (the gains, every episode's cost, the objective) and one
``seed_<s>/`` per training seed with the episode's config.yaml and
metrics.json.

After the sweep, the ``TuningReport`` callback (``hydra.callbacks`` in
conf/tune.yaml) reads the sweeper's ``optimization_results.yaml``, runs the
default gains and the best gains on the training seeds (the tuned ones must
reproduce the sweep's best value) and on the held-out seeds, writes
``tuning_report.json`` and ``tuning_report.md`` into the sweep directory and
prints the markdown. ``python -m research.tune --report DIR`` (or
``report(DIR)``) does the same on an existing sweep directory: it recomposes
the sweep's config from conf/ and the overrides the callback saved in
``DIR/tune_sweep.yaml``, and refuses if conf/ no longer gives the same config.

Every random draw is seeded: the TPE sampler by ``hydra.sweeper.sampler.seed``,
each scene and episode by its seed; the same command gives the same trials,
the same best gains and the same report (but the wall times).
"""

from __future__ import annotations

import json
import logging
import math
import os
import statistics
import sys
import time
from collections import Counter
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Optional

import hydra
from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf, open_dict, read_write

from research.config import ConfigError, RunConfig, ScenarioConfig, full_error, register_configs, to_run_config
from research.episode.metrics import write_json_atomic, write_text_atomic
from research.run import run

log = logging.getLogger(__name__)

CONF = Path(__file__).resolve().parents[1] / "conf"
TRIAL_FILE = "trial.json"
SWEEP_FILE = "tune_sweep.yaml"  # written by TuningReport before the first trial
RESULTS_FILE = "optimization_results.yaml"  # written by the Optuna sweeper after the last
REPORT_JSON = "tuning_report.json"
REPORT_MD = "tuning_report.md"


# --------------------------------------------------------------------------
# schema
# --------------------------------------------------------------------------


@dataclass
class TuneConfig:
    """What a trial is scored on, and what the report holds out."""

    # Seeds of the scenes the objective is the mean over (the family draws one
    # scene per seed). Ten: one trial of IAPF-MVVO is then about 10 s here.
    train_seeds: list[int] = field(default_factory=lambda: list(range(10)))
    # Seeds the report evaluates default and tuned gains on; never seen by the
    # search. Twenty, from 100: far from the training seeds, twice as many.
    test_seeds: list[int] = field(default_factory=lambda: list(range(100, 120)))
    # Cost of an episode that does not reach the goal. A reached episode costs
    # its time ratio, at most max_time / straight-line time: with the
    # families' default max_time (3 d / v_max + 20 s) and their 8-11.3 m
    # start-goal distances that is at most 3 + 20 / 16 = 4.25. 10 is above any
    # success, so the search first buys reliability, then speed; one failure
    # in ten seeds adds 1.0 to the mean, the price of a run twice as long.
    failure_cost: float = 10.0


@dataclass
class TuneRunConfig(RunConfig):
    """conf/tune.yaml: a run's groups plus the tune node. ``seed`` is not
    used: each episode takes one of the tune seeds."""

    tune: TuneConfig = field(default_factory=TuneConfig)


def register_tune_configs() -> None:
    """Register the run schemas and base_tune_config (idempotent)."""
    register_configs()
    ConfigStore.instance().store(name="base_tune_config", node=TuneRunConfig)


register_tune_configs()


def validate_tune(tune: TuneConfig) -> None:
    """ConfigError naming the field: empty, negative, repeated or shared seeds,
    a failure cost that is not a finite number > 0."""
    for name in ("train_seeds", "test_seeds"):
        seeds = getattr(tune, name)
        if not seeds:
            raise ConfigError(f"tune.{name} must not be empty")
        if any(s < 0 for s in seeds):
            raise ConfigError(f"tune.{name} must be seeds >= 0, got {list(seeds)}")
        repeated = sorted(s for s, n in Counter(seeds).items() if n > 1)
        if repeated:
            raise ConfigError(f"tune.{name} repeats seeds {repeated}: each seed is one scene, counted once")
    shared = sorted(set(tune.train_seeds) & set(tune.test_seeds))
    if shared:
        raise ConfigError(
            f"tune.train_seeds and tune.test_seeds share seeds {shared}: held-out seeds must be unseen by the search"
        )
    if not (math.isfinite(tune.failure_cost) and tune.failure_cost > 0.0):
        raise ConfigError(f"tune.failure_cost must be a finite number > 0, got {tune.failure_cost}")


def to_tune_config(cfg: DictConfig) -> TuneRunConfig:
    """The typed config of a composed conf/tune.yaml (a ``hydra`` node, as in
    a callback's config, is left out), validated."""
    if "hydra" in cfg:
        cfg = cfg.copy()
        with read_write(cfg), open_dict(cfg):
            del cfg["hydra"]
    typed = to_run_config(cfg)
    if not isinstance(typed, TuneRunConfig):
        raise ConfigError("this config has no tune node: experiment=tune_* belongs to `python -m research.tune`")
    validate_tune(typed.tune)
    if typed.family is None:
        raise ConfigError("tuning needs family=NAME: with a fixed scenario every seed is the same scene")
    return typed


def config_yaml(cfg: RunConfig) -> str:
    """The resolved config as YAML (typed dataclasses -> text)."""
    return OmegaConf.to_yaml(OmegaConf.structured(cfg))


def gains_dict(cfg: RunConfig) -> dict:
    """cfg.gains as a plain dict (for JSON)."""
    return OmegaConf.to_container(OmegaConf.structured(cfg.gains))


def with_params(cfg: TuneRunConfig, params: dict[str, Any]) -> TuneRunConfig:
    """cfg with the sweeper's dotted parameters (``{"gains.eta": 2.0}``) set,
    checked against the schema and validated like any run config."""
    node = OmegaConf.structured(cfg)
    for key, value in params.items():
        if OmegaConf.select(node, key, default="__missing__") == "__missing__":
            raise ConfigError(f"{RESULTS_FILE}: parameter {key!r} is not a config key")
        OmegaConf.update(node, key, value)
    return to_tune_config(node)


# --------------------------------------------------------------------------
# the objective
# --------------------------------------------------------------------------


def straight_line_time(scenario: ScenarioConfig) -> float:
    """|goal - start| / max_speed [s]: the time of a direct run at full speed."""
    return math.dist(scenario.robot.start, scenario.goal.position) / scenario.robot.max_speed


def episode_cost(metrics: dict, straight_time: float, failure_cost: float) -> float:
    """time_to_goal / straight_time if the episode reached the goal, else
    failure_cost (module docstring)."""
    if metrics["reached"]:
        return metrics["time_to_goal"] / straight_time
    return failure_cost


def episode_config(cfg: TuneRunConfig, seed: int) -> RunConfig:
    """The plain RunConfig of one episode: cfg without its tune node, at seed."""
    values = {f.name: getattr(cfg, f.name) for f in fields(RunConfig)}
    return RunConfig(**{**values, "seed": seed, "output_dir": None})


def evaluate(cfg: TuneRunConfig, seeds: list[int], out_dir: Path, overwrite: bool = False) -> list[dict]:
    """Run cfg's planner and gains on the scene of each seed, each episode into
    ``out_dir/seed_<s>/`` (config.yaml, metrics.json), and return one record
    per episode: seed, outcome, time_to_goal [s], straight_line_time [s],
    time_ratio (None unless reached), cost, min_clearance [m]."""
    from research.world.families import generate

    records = []
    for seed in seeds:
        episode = replace(episode_config(cfg, seed), overwrite=overwrite or cfg.overwrite)
        metrics = run(episode, Path(out_dir) / f"seed_{seed}", config_yaml(episode))
        straight = straight_line_time(generate(cfg.family, seed))
        cost = episode_cost(metrics, straight, cfg.tune.failure_cost)
        if metrics["reached"] and cost > cfg.tune.failure_cost:
            log.warning(
                "seed %d reached the goal at time ratio %.3g, above tune.failure_cost %.3g: "
                "the search would prefer failing", seed, cost, cfg.tune.failure_cost,
            )
        records.append({
            "seed": seed,
            "scenario": metrics["scenario"],
            "outcome": metrics["outcome"],
            "time_to_goal": metrics["time_to_goal"],
            "straight_line_time": straight,
            "time_ratio": cost if metrics["reached"] else None,
            "cost": cost,
            "min_clearance": metrics["min_clearance"],
        })
    return records


def summarise(records: list[dict]) -> dict:
    """Success rate, mean cost, median time ratio (reached episodes only;
    None if none reached), episodes that collided, the smallest and the median
    of the episodes' min_clearance [m], outcome counts."""
    ratios = [r["time_ratio"] for r in records if r["time_ratio"] is not None]
    clearances = [r["min_clearance"] for r in records if r["min_clearance"] is not None]
    outcomes = Counter(r["outcome"] for r in records)
    return {
        "seeds": [r["seed"] for r in records],
        "episodes": len(records),
        "reached": len(ratios),
        "success_rate": len(ratios) / len(records),
        "mean_cost": statistics.fmean(r["cost"] for r in records),
        "median_time_ratio": statistics.median(ratios) if ratios else None,
        "collisions": outcomes.get("collision", 0),
        "min_clearance": min(clearances) if clearances else None,
        "median_min_clearance": statistics.median(clearances) if clearances else None,
        "outcomes": dict(sorted(outcomes.items())),
    }


def run_trial(cfg: TuneRunConfig, out_dir: Path) -> dict:
    """One trial: cfg's gains on every training seed. Writes
    ``out_dir/trial.json`` and returns it; ``["objective"]`` is the mean cost."""
    records = evaluate(cfg, cfg.tune.train_seeds, out_dir)
    trial = {
        "planner": cfg.planner.name,
        "family": cfg.family.name,
        "gains": gains_dict(cfg),
        "failure_cost": cfg.tune.failure_cost,
        "objective": statistics.fmean(r["cost"] for r in records),
        "summary": summarise(records),
        "episodes": records,
    }
    write_json_atomic(Path(out_dir) / TRIAL_FILE, trial)
    return trial


# --------------------------------------------------------------------------
# the report
# --------------------------------------------------------------------------


def sweep_overrides(task_overrides: list[str]) -> list[str]:
    """The task overrides that are values, not search dimensions: what the
    config of the sweep is composed from."""
    parsed = OverridesParser.create().parse_overrides(list(task_overrides))
    return [o.input_line for o in parsed if not o.is_sweep_override()]


def compose_tune_config(overrides: list[str]) -> TuneRunConfig:
    """conf/tune.yaml composed with ``overrides`` (Hydra's compose API)."""
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        return to_tune_config(compose(config_name="tune", overrides=list(overrides)))


def _load_sweep(sweep_dir: Path) -> tuple[dict, dict]:
    """tune_sweep.yaml and optimization_results.yaml of a sweep directory."""
    loaded = []
    for name, by in ((SWEEP_FILE, "the TuningReport callback"), (RESULTS_FILE, "the Optuna sweeper")):
        path = sweep_dir / name
        if not path.is_file():
            raise ConfigError(f"{path} does not exist (written by {by}): not a finished tuning sweep")
        loaded.append(OmegaConf.to_container(OmegaConf.load(path)))
    return loaded[0], loaded[1]


def _trials(sweep_dir: Path, n_trials: int) -> list[dict]:
    """Every finished trial of the sweep: job number, its objective, its gains."""
    out = []
    for num in range(n_trials):
        path = sweep_dir / str(num) / TRIAL_FILE
        if path.is_file():
            trial = json.loads(path.read_text())
            out.append({"number": num, "objective": trial["objective"], "gains": trial["gains"]})
    return out


def report(sweep_dir: Path, cfg: TuneRunConfig | None = None) -> dict:
    """Evaluate the default and the best gains of a finished sweep on the
    training and the held-out seeds; write tuning_report.json and
    tuning_report.md into ``sweep_dir`` and return the report.

    cfg is the sweep's config with the default gains (the callback passes its
    own); None recomposes it from conf/ and the overrides in tune_sweep.yaml.
    """
    sweep_dir = Path(sweep_dir)
    sweep, results = _load_sweep(sweep_dir)
    if cfg is None:
        cfg = compose_tune_config(sweep["overrides"])
        if config_yaml(cfg) != sweep["config"]:
            raise ConfigError(
                f"conf/ with the overrides {sweep['overrides']} no longer gives the config of the sweep in "
                f"{sweep_dir} ({SWEEP_FILE}: config): rerun the sweep"
            )
    if "best_params" not in results:
        raise ConfigError(f"{sweep_dir / RESULTS_FILE} has no best_params (a multi-objective study?)")
    best = dict(results["best_params"])
    tuned = with_params(cfg, best)
    started = time.monotonic()
    evaluated = {}
    for split, seeds in (("train", cfg.tune.train_seeds), ("heldout", cfg.tune.test_seeds)):
        for name, setting in (("default", cfg), ("tuned", tuned)):
            log.info("report: %s gains on the %s seeds %s", name, split, seeds)
            # the report is made anew from the sweep each time: its episodes replace the last report's
            records = evaluate(setting, seeds, sweep_dir / "report" / split / name, overwrite=True)
            evaluated.setdefault(split, {})[name] = {**summarise(records), "episodes_detail": records}
    reproduced = math.isclose(evaluated["train"]["tuned"]["mean_cost"], results["best_value"], rel_tol=1e-12)
    if not reproduced:
        log.warning(
            "the best gains give a train mean cost of %.6g, not the sweep's best value %.6g",
            evaluated["train"]["tuned"]["mean_cost"], results["best_value"],
        )
    default_node = OmegaConf.structured(cfg)
    rep = {
        "planner": cfg.planner.name,
        "family": cfg.family.name,
        "objective": "mean over train_seeds of time_to_goal / (|goal - start| / max_speed) if reached, "
                     "else failure_cost",
        "failure_cost": cfg.tune.failure_cost,
        "train_seeds": list(cfg.tune.train_seeds),
        "test_seeds": list(cfg.tune.test_seeds),
        "sampler": sweep["sampler"],
        "n_trials": sweep["n_trials"],
        "search_space": sweep["search_space"],
        "overrides": sweep["overrides"],
        "best_params": best,
        "best_value": results["best_value"],
        "best_value_reproduced": reproduced,
        "gains": {"default": gains_dict(cfg), "tuned": gains_dict(tuned)},
        "params": {"default": {k: OmegaConf.select(default_node, k) for k in best}, "tuned": best},
        "train": evaluated["train"],
        "heldout": evaluated["heldout"],
        "trials": _trials(sweep_dir, sweep["n_trials"]),
        # [s] first trial to optimization_results.yaml, and this evaluation
        "sweep_seconds": (sweep_dir / RESULTS_FILE).stat().st_mtime - sweep["started_at"],
        "report_seconds": time.monotonic() - started,
    }
    write_json_atomic(sweep_dir / REPORT_JSON, rep)
    write_text_atomic(sweep_dir / REPORT_MD, markdown(rep))
    return rep


def _num(x: float | None, digits: int = 3) -> str:
    return "n/a" if x is None else f"{x:.{digits}g}"


def _seeds(seeds: list[int]) -> str:
    """[0, 1, ..., 9] -> '0-9' when consecutive."""
    if len(seeds) > 2 and list(seeds) == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(map(str, seeds))


def markdown(rep: dict) -> str:
    """The report as a markdown page: the gains, then the two splits."""
    seed = rep["sampler"].get("seed")
    lines = [
        f"# Gain tuning: {rep['planner']} on {rep['family']}",
        "",
        f"{rep['n_trials']} trials of {rep['sampler']['_target_'].rsplit('.', 1)[-1]} (seed {seed}) on train seeds "
        f"{_seeds(rep['train_seeds'])}; held-out seeds {_seeds(rep['test_seeds'])}. Cost of an episode: "
        f"time_to_goal / (|goal - start| / max_speed) if reached, else {rep['failure_cost']:g}; lower is better. "
        f"Sweep {rep['sweep_seconds']:.0f} s, this report {rep['report_seconds']:.0f} s.",
        "",
        "| gain | searched | default | tuned |",
        "|---|---|---|---|",
    ]
    for key, value in rep["best_params"].items():
        space = rep["search_space"].get(key, "")
        lines.append(f"| `{key}` | `{space}` | {rep['params']['default'][key]} | {_num(value, 4)} |")
    train, held = rep["train"], rep["heldout"]
    columns = (train["default"], train["tuned"], held["default"], held["tuned"])
    n_train, n_held = len(rep["train_seeds"]), len(rep["test_seeds"])
    lines += [
        "",
        f"| | train, default ({n_train}) | train, tuned ({n_train}) | held-out, default ({n_held}) "
        f"| held-out, tuned ({n_held}) |",
        "|---|---|---|---|---|",
    ]
    for name, fmt in (
        ("success rate", lambda s: f"{s['reached']}/{s['episodes']}"),
        ("mean cost", lambda s: _num(s["mean_cost"])),
        ("median time ratio (reached)", lambda s: _num(s["median_time_ratio"])),
        ("collisions", lambda s: str(s["collisions"])),
        ("min clearance [m], smallest / median",
         lambda s: f"{_num(s['min_clearance'])} / {_num(s['median_min_clearance'])}"),
        ("outcomes", lambda s: ", ".join(f"{k} {v}" for k, v in s["outcomes"].items())),
    ):
        lines.append(f"| {name} | " + " | ".join(fmt(c) for c in columns) + " |")
    if train["default"]["mean_cost"] < train["tuned"]["mean_cost"]:
        lines += ["", "The default gains were not a trial, and they beat every trial on the train seeds: "
                      "more trials, or a search space around them."]
    if not rep["best_value_reproduced"]:
        lines += ["", f"Warning: the best gains did not reproduce the sweep's best value {rep['best_value']:.6g}."]
    return "\n".join(lines) + "\n"


class TuningReport(Callback):
    """Hydra callback of conf/tune.yaml: checks the config and saves it before
    the first trial (tune_sweep.yaml), writes the report after the last."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        cfg = _or_exit(lambda: to_tune_config(config))
        sweep_dir = Path(config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        task = list(config.hydra.overrides.task)
        parsed = OverridesParser.create().parse_overrides(task)
        space = dict(config.hydra.sweeper.get("params") or {})
        space.update({o.get_key_element(): o.get_value_element_as_str() for o in parsed if o.is_sweep_override()})
        sweep = {
            "overrides": sweep_overrides(task),
            "search_space": space,
            "sampler": OmegaConf.to_container(config.hydra.sweeper.sampler),
            "n_trials": config.hydra.sweeper.n_trials,
            "n_jobs": config.hydra.sweeper.n_jobs,
            "started_at": time.time(),
            "config": config_yaml(cfg),
        }
        write_text_atomic(sweep_dir / SWEEP_FILE, OmegaConf.to_yaml(OmegaConf.create(sweep)))

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        from hydra.core.utils import configure_log

        # the last trial's logging config still writes into its directory
        configure_log(config.hydra.hydra_logging, config.hydra.verbose)
        cfg = to_tune_config(config)
        rep = _or_exit(lambda: report(Path(config.hydra.sweep.dir), cfg))
        print(markdown(rep), end="")
        print(f"report: {Path(config.hydra.sweep.dir) / REPORT_MD}")
        sys.stdout.flush()


# --------------------------------------------------------------------------
# entry points
# --------------------------------------------------------------------------


def _or_exit(fn):
    """fn(), or bad input as one line on stderr and exit code 2
    (HYDRA_FULL_ERROR=1: the traceback)."""
    try:
        return fn()
    except ConfigError as err:
        if full_error():
            raise
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)


_STARTED: list[bool] = []  # main's body has started (research.run.hydra_cli)


@hydra.main(version_base="1.3", config_path=str(CONF), config_name="tune")
def main(cfg: DictConfig) -> float:
    """One trial: the objective of cfg's gains on the training seeds."""
    _STARTED.append(True)
    typed = _or_exit(lambda: to_tune_config(cfg))
    out_dir = Path(typed.output_dir) if typed.output_dir else Path(HydraConfig.get().runtime.output_dir)
    trial = _or_exit(lambda: run_trial(typed, out_dir))
    s = trial["summary"]
    log.info(
        "%s on %s, seeds %s: objective %.4f (reached %d/%d, median time ratio %s)",
        typed.planner.name, typed.family.name, _seeds(typed.tune.train_seeds), trial["objective"],
        s["reached"], s["episodes"], _num(s["median_time_ratio"]),
    )
    return trial["objective"]


def cli(argv: Optional[list[str]] = None) -> None:
    """``--report DIR``: the report of an existing sweep; otherwise Hydra."""
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--report"]:
        if len(argv) != 2:
            print("usage: python -m research.tune --report SWEEP_DIR", file=sys.stderr)
            sys.exit(2)
        rep = _or_exit(lambda: report(Path(argv[1])))
        print(markdown(rep), end="")
        return
    from research.run import hydra_cli

    hydra_cli(main, lambda: bool(_STARTED))


if __name__ == "__main__":
    # Run the importable module's cli, not this __main__ copy's: Hydra imports
    # research.tune for the callback, and both must share one TuneRunConfig.
    from research.tune import cli as _cli

    _cli()
