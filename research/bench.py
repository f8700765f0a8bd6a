"""``python -m research.bench [--repeats 5]``: what an episode of the paper's
5.1 case costs, per planner, with and without the .rrd log.

Wall-clock timing lives here, never in the tests. For each planner: the
median planner step [us], the median episode time with logging off and on
(each over ``repeats`` runs, the first warm-up run discarded) and their ratio.
Prints a markdown table.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from hydra import compose, initialize_config_dir

from research.config import register_configs, to_run_config
from research.metrics import episode_metrics
from research.planners import build_planner
from research.recording import Recorder
from research.scenario import build_scenario
from research.simulate import simulate

CONF = Path(__file__).resolve().parents[1] / "conf"


def episode_seconds(cfg, logged: bool, out: Path) -> tuple[float, dict]:
    scenario = build_scenario(cfg.scenario)
    planner = build_planner(cfg.planner, cfg.gains)
    t0 = time.perf_counter()
    sink = None
    if logged:
        sink = Recorder.for_run(out / "episode.rrd", scenario=scenario, planner=planner, seed=cfg.seed,
                                dt=cfg.sim.dt, config_yaml=f"bench {planner.name}")
    episode = simulate(scenario, planner, cfg.sim, np.random.default_rng(cfg.seed), seed=cfg.seed, sink=sink)
    return time.perf_counter() - t0, episode_metrics(episode)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m research.bench", description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--scenario", default="two_static")
    args = parser.parse_args(argv)
    register_configs()
    print(f"scenario {args.scenario}, {args.repeats} runs each (median), after one warm-up run\n")
    print("| planner | steps | step [us] | episode, no log [ms] | episode, logged [ms] | logged / not |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp, initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        for planner in ("apf", "iapf", "vo_tg", "vo_mv", "iapf_sa", "iapf_mvvo"):
            cfg = to_run_config(compose(config_name="config", overrides=[f"scenario={args.scenario}", f"planner={planner}"]))
            times = {False: [], True: []}
            for logged in (False, True):
                episode_seconds(cfg, logged, Path(tmp))  # warm-up
                for _ in range(args.repeats):
                    seconds, m = episode_seconds(cfg, logged, Path(tmp))
                    times[logged].append(seconds)
            off, on = np.median(times[False]) * 1e3, np.median(times[True]) * 1e3
            print(f"| {planner} | {m['steps']} | {m['step_compute_us']:.0f} | {off:.0f} | {on:.0f} | {on / off:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
