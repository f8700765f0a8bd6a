"""Shared test helpers: compose the project's configs without the CLI;
start a command as a terminal would and interrupt it with Ctrl-C."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from research.config import RunConfig, register_configs, to_run_config

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"

register_configs()


def pytest_configure(config):
    """Before any test worker starts, compile (or load) every numba kernel
    once, in two processes: each worker then loads them from the on-disk
    cache instead of both compiling the same kernels at once on a fresh
    checkout."""
    if hasattr(config, "workerinput"):  # a pytest-xdist worker: its controller did it
        return
    from research.run import compile_kernels

    compile_kernels()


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

    def world(self, frame):
        self.frames.append(frame)

    def close(self, episode):
        pass


@pytest.fixture
def compose_config():
    return compose_run


def start_as_in_a_terminal(cmd: list[str], **kwargs) -> subprocess.Popen:
    """``cmd`` in a process group of its own, SIGINT not ignored (a
    background job's is), so that ``interrupt`` can send what Ctrl-C sends."""
    return subprocess.Popen(cmd, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL), **kwargs)


def interrupt(proc: subprocess.Popen, ready, group: bool = True, timeout_s: float = 40.0) -> None:
    """Once ``ready()`` is true (it must become so, polled for 60 s), SIGINT
    to ``proc``'s process group (Ctrl-C in a terminal) or to ``proc`` alone,
    and wait for it to exit; if it does not within ``timeout_s``, or anything
    fails, its group is killed."""
    try:
        assert wait_for(ready), "the process never got ready to be interrupted"
        if group:
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGINT)
        proc.wait(timeout=timeout_s)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def wait_for(predicate, timeout: float = 60.0) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if predicate():
            return True
        time.sleep(0.05)
    return False


def alive_in_group(pgid: int) -> list[int]:
    """The processes of process group ``pgid`` that are not zombies (the
    init of some containers reaps orphans late: multiprocessing's resource
    tracker, which a sweep's fork server needs, exits after the launching
    process and is an orphan for a moment)."""
    alive = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            alive.append(int(entry))
    return alive


@pytest.fixture(scope="module")
def strict_rerun():
    """rerun raises on bad data instead of warning, for the module that asks
    (``pytestmark = pytest.mark.usefixtures("strict_rerun")``)."""
    import rerun as rr

    before = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(before)
