"""hydra/launcher=ray_local runs an experiment's sweep on a Ray instance kept
on this machine: the sweep's jobs write complete runs, and while it runs, every TCP socket listening and every unconnected UDP socket
of every process it started (the launching process, Ray's GCS, raylet,
agents, monitors and workers) is bound to 127.0.0.1 or ::1; once the sweep
has exited, none of those processes is left."""

import ipaddress
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from tests.conftest import ROOT, alive_in_group, wait_for

LOOPBACK = {ipaddress.ip_address("127.0.0.1"), ipaddress.ip_address("::1")}


def bound_to_loopback(ip: str) -> bool:
    address = ipaddress.ip_address(ip.split("%")[0])
    if address.version == 6 and address.ipv4_mapped is not None:
        address = address.ipv4_mapped  # ::ffff:127.0.0.1, an IPv6 socket bound to IPv4's loopback
    return address in LOOPBACK


def listening(process, psutil) -> list[tuple[str, str, int]]:
    """(protocol, ip, port) of each socket ``process`` serves on: TCP in
    LISTEN, UDP not connected to a peer (it takes datagrams from anyone)."""
    found = []
    for c in process.net_connections(kind="inet"):
        if c.type == socket.SOCK_STREAM and c.status == psutil.CONN_LISTEN:
            found.append(("tcp", c.laddr.ip, c.laddr.port))
        elif c.type == socket.SOCK_DGRAM and c.laddr and not c.raddr:
            found.append(("udp", c.laddr.ip, c.laddr.port))
    return found


@pytest.mark.skipif(os.environ.get("RESEARCH_SKIP_RAY") == "1", reason="RESEARCH_SKIP_RAY=1")
def test_a_ray_local_sweep_listens_on_loopback_only_and_leaves_no_process(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_ray_launcher", reason="the ray extra is not installed")
    psutil = pytest.importorskip("psutil", reason="psutil lists the sockets (it comes with ray)")
    # no token: what keeps others out is then the binding alone (and no
    # token file is written into $HOME)
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0", RAY_AUTH_MODE="disabled")
    sweep = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "research.run", "-m", "experiment=benchmark", "hydra/launcher=ray_local",
           "hydra.launcher.ray.init.num_cpus=2", "planner=iapf,iapf_mvvo", "family=crowd", "seed=0,1",
           f"hydra.sweep.dir={sweep}"]
    log = tmp_path / "sweep.log"  # a file, not a pipe: nobody reads while the poll runs
    with open(log, "w") as out:
        proc = subprocess.Popen(cmd, cwd=ROOT, env=env, start_new_session=True, stdout=out, stderr=subprocess.STDOUT)
    root = psutil.Process(proc.pid)
    # pid -> (process, every command line it showed): caught between fork and
    # exec a process shows its parent's or none, and a worker renames itself
    # after its task, so no single reading names it
    seen = {}
    sockets = {}  # (pid, protocol, ip, port) -> that pid's command lines, as they grow
    deadline = time.monotonic() + 300
    try:
        while proc.poll() is None and time.monotonic() < deadline:  # Ray's servers live for the whole sweep: many polls
            try:
                tree = [root, *root.children(recursive=True)]
            except psutil.NoSuchProcess:
                break
            for p in tree:
                try:
                    seen.setdefault(p.pid, (p, set()))[1].add(" ".join(p.cmdline()))
                    for s in listening(p, psutil):
                        sockets.setdefault((p.pid, *s), seen[p.pid][1])
                except (psutil.NoSuchProcess, psutil.ZombieProcess):
                    pass
            time.sleep(0.2)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == 0, log.read_text()[-3000:]
    assert "Ray Launcher is launching 4 jobs" in log.read_text()
    # each Ray job wrote a complete run, whose log gives back its metrics
    from research.aggregate import aggregate
    from research.log.reader import load_run, metrics_from_log

    _, swept, _ = aggregate(sweep, plots=False)
    assert len(swept.runs) == 4 and not swept.incomplete
    for m in swept.runs:
        from_log = metrics_from_log(load_run(m["_dir"] / "episode.rrd"))
        assert from_log["outcome"] == m["outcome"] and from_log["path_length"] == m["path_length"]
    lines = {key: f"{key[1]} {key[2]}:{key[3]}  pid {key[0]} {' | '.join(sorted(c[:120] for c in cmds if c))}"
             for key, cmds in sorted(sockets.items())}
    # the poll saw the instance: the GCS, the raylet and a worker each serve on a port
    # (a worker is seen before or after it names itself after its task)
    for parts in (["gcs_server"], ["raylet/raylet"], ["workers/default_worker.py", "ray::IDLE", "ray::_run_job"]):
        assert any(part in cmd for cmds in sockets.values() for cmd in cmds for part in parts), \
            f"no listening {parts} process seen:\n" + "\n".join(lines.values())
    beyond = [line for key, line in lines.items() if not bound_to_loopback(key[2])]
    assert beyond == [], "listening beyond loopback:\n" + "\n".join(beyond)

    def alive(p):
        try:
            return p.is_running() and p.status() != psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            return False

    def left():
        return [" | ".join(sorted(c for c in cmds if c)) for p, cmds in seen.values() if alive(p)]

    assert wait_for(lambda: not left() and not alive_in_group(proc.pid), timeout=15), \
        f"outlived the sweep: {[cmd[:120] for cmd in left()]} (process group: {alive_in_group(proc.pid)})"
