"""Shared test helpers: compose the project's configs without the CLI."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from research.config import RunConfig, register_configs, to_run_config

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"

register_configs()


def compose_run(overrides: list[str] | None = None, config_dir: Path = CONF):
    """The composed DictConfig and its typed RunConfig for the overrides."""
    with initialize_config_dir(version_base="1.3", config_dir=str(config_dir)):
        cfg = compose(config_name="config", overrides=list(overrides or []))
    return cfg, to_run_config(cfg)


class Frames:
    """A simulation sink that keeps every frame (to check diagnostics)."""

    def __init__(self):
        self.frames = []

    def record(self, frame):
        self.frames.append(frame)

    def close(self, episode):
        pass


@pytest.fixture
def compose_config():
    return compose_run
