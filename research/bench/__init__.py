"""The benchmark: ``python -m research.bench`` times the per-step, growth,
sweep and first-run targets (research/bench/benchmark.py) on its own scenes
(research/bench/scenes.py). The library never imports this package."""
