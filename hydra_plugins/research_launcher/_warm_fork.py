"""Workers forked from one warmed-up copy of the launching process.

With plain ``fork`` every worker is a copy of the launching process made at
the launcher's setup, and each then runs the warm-up itself (rerun's import,
numba's cache: about 1 s of CPU). Two workers pay it twice, on a 2-core
machine at the same time as the sweeper's check of the configs in the
launching process: three processes on two cores.

Here the launching process forks *one* copy at setup, the server. The server
runs the warm-up once (on the other core, while the sweeper checks the
configs), freezes what it loaded out of the garbage collector's scans, and
then serves as a fork server: every worker is a fork of it, warm from its
first instruction. Workers that replace the old ones after
``jobs_per_worker`` jobs are forked warm too.

The serving is Python's own ``multiprocessing.forkserver``: its server loop
(``forkserver.main``), its protocol (the worker's pipes and the pool's
queues passed over a unix socket, the exit code read back from the
server), and its ``Popen``; only the server is started by ``os.fork``
instead of a fresh interpreter, so it holds Hydra's state and the
launching process's imports already. A worker is then a grandchild of the
launching process, waited for by the server, as with ``forkserver``.
``forkserver.main``, ``connect_to_new_process`` and
``popen_forkserver.Popen`` are the same in CPython 3.11, 3.12 and 3.13, and
tests/test_launcher.py passes on 3.11.7, 3.12.1 and 3.13.0.

Forking after the warm-up is safe for what it loads: rerun starts its
threads only when a recording starts (none does in the server), and numba
loads machine code without threads.
"""

from __future__ import annotations

import os
import signal
import socket
import time
from multiprocessing import connection, forkserver, popen_forkserver, process, resource_tracker, util
from multiprocessing.context import ForkServerContext, reduction, set_spawning_popen
from typing import Optional

# the servers of this process by key: a process object carries its server's
# key (it is pickled to the child, the server is not) and _Popen finds it here
_SERVERS: dict[int, "WarmForkServer"] = {}


class WarmForkServer(forkserver.ForkServer):
    """``forkserver.ForkServer``, started as a fork of this process that
    runs ``prepare`` (Hydra's state, the warm-up) before it serves."""

    def __init__(self, prepare) -> None:
        super().__init__()
        self._prepare = prepare
        self.key = id(self)
        self._ready_fd: Optional[int] = None  # read end of the pipe the server writes to once prepared
        _SERVERS[self.key] = self

    @property
    def pid(self) -> Optional[int]:
        return self._forkserver_pid

    def ensure_running(self) -> None:
        with self._lock:
            _SERVERS[self.key] = self
            resource_tracker.ensure_running()  # the workers' queues' semaphores are registered with it
            if self._forkserver_pid is not None:
                pid, _ = os.waitpid(self._forkserver_pid, os.WNOHANG)
                if not pid:
                    return  # alive
                os.close(self._forkserver_alive_fd)  # died (killed): a new one below
                self._forkserver_address = self._forkserver_alive_fd = self._forkserver_pid = None
                self._close_ready()
            with socket.socket(socket.AF_UNIX) as listener:
                address = connection.arbitrary_address("AF_UNIX")
                listener.bind(address)
                if not util.is_abstract_socket_namespace(address):
                    os.chmod(address, 0o600)
                listener.listen()
                # every client (this process, each worker) holds the write
                # end: the server exits once all of them have closed it
                alive_r, alive_w = os.pipe()
                ready_r, ready_w = os.pipe()
                pid = os.fork()
                if pid == 0:
                    os.close(alive_w)
                    os.close(ready_r)
                    _serve(listener.fileno(), alive_r, ready_w, self._prepare)  # never returns
                os.close(alive_r)
                os.close(ready_w)
            self._forkserver_address, self._forkserver_alive_fd, self._forkserver_pid = address, alive_w, pid
            self._ready_fd = ready_r

    def wait_ready(self) -> None:
        """Block until the server has run its ``prepare`` (at once when it
        has). Nothing is half-started while this waits, so a Ctrl-C here
        leaves no worker behind (a worker's start, once the server serves,
        takes milliseconds). A server that died preparing raises."""
        self.ensure_running()
        if self._ready_fd is None:
            return
        if os.read(self._ready_fd, 1) != b"1":
            pid = self._forkserver_pid
            self._close_ready()
            raise RuntimeError(f"the sweep's fork server (process {pid}) exited before it forked a worker; "
                               f"its own error, if any, is printed above")
        self._close_ready()

    def _close_ready(self) -> None:
        if self._ready_fd is not None:
            os.close(self._ready_fd)
            self._ready_fd = None

    def stop(self, timeout_s: float = 10.0) -> None:
        """Ask the server to exit (it does once every worker has exited too)
        and reap it; killed if it is still there after ``timeout_s``."""
        with self._lock:
            if self._forkserver_pid is None:
                _SERVERS.pop(self.key, None)
                return
            os.close(self._forkserver_alive_fd)
            self._close_ready()
            pid, self._forkserver_pid, self._forkserver_alive_fd = self._forkserver_pid, None, None
            address, self._forkserver_address = self._forkserver_address, None
            deadline = time.monotonic() + timeout_s
            while os.waitpid(pid, os.WNOHANG)[0] == 0:
                if time.monotonic() > deadline:
                    os.kill(pid, signal.SIGKILL)
                    os.waitpid(pid, 0)
                    break
                time.sleep(0.01)
            if address and not util.is_abstract_socket_namespace(address):
                try:
                    os.unlink(address)
                except FileNotFoundError:
                    pass
        _SERVERS.pop(self.key, None)


def _serve(listener_fd: int, alive_r: int, ready_w: int, prepare) -> None:
    """The server's life: ``prepare()``, a byte on ``ready_w``, then
    Python's fork-server loop, which returns (SystemExit) when every client
    has gone; then it reaps the workers it forked that have not been reaped
    yet (a worker's exit and the clients' going can come together), so none
    is left a zombie. Ctrl-C in a terminal reaches the server too; it ignores
    it (as Python's fork server does), and the workers it forks get the
    handler back."""
    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        prepare()
        os.write(ready_w, b"1")
        os.close(ready_w)
        forkserver.main(listener_fd, alive_r, preload=[])
    except SystemExit:
        _reap_children()
    except BaseException:  # noqa: BLE001  reported; the launching process sees no worker start
        import traceback

        traceback.print_exc()
        code = 1
    finally:
        os._exit(code)  # no interpreter teardown: nothing here is the server's own to clean up


def _reap_children(timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return  # none left
        if pid == 0:
            time.sleep(0.01)  # a child still exiting


class _Popen(popen_forkserver.Popen):
    """``popen_forkserver.Popen`` asking the process's server for the child
    (the stdlib one asks the module's own server)."""

    def _launch(self, process_obj) -> None:
        import io

        from multiprocessing import spawn

        server = _SERVERS[process_obj._server_key]
        prep_data = spawn.get_preparation_data(process_obj._name)
        buf = io.BytesIO()
        set_spawning_popen(self)
        try:
            reduction.dump(prep_data, buf)
            reduction.dump(process_obj, buf)
        finally:
            set_spawning_popen(None)
        try:
            self.sentinel, w = server.connect_to_new_process(self._fds)
            _parent_w = os.dup(w)  # the child's sentinel of this process, as in the stdlib
            self.finalizer = util.Finalize(self, util.close_fds, (_parent_w, self.sentinel))
            with open(w, "wb", closefd=True) as f:
                f.write(buf.getbuffer())
            self.pid = forkserver.read_signed(self.sentinel)
        except (OSError, EOFError) as err:
            raise RuntimeError(
                f"the sweep's fork server (process {server.pid}) exited before it forked a worker "
                f"({type(err).__name__}: {err}); its own error, if any, is printed above") from err


class _Process(process.BaseProcess):
    _start_method = "forkserver"

    @staticmethod
    def _Popen(process_obj):
        return _Popen(process_obj)


class WarmForkContext(ForkServerContext):
    """A multiprocessing context for ``ProcessPoolExecutor`` whose processes
    are forked by ``server``. To everything else it is the ``forkserver``
    context (named semaphores, fds passed to the children)."""

    def __init__(self, server: "WarmForkServer") -> None:
        self._server_key = server.key

    def Process(self, *args, **kwargs) -> _Process:  # noqa: N802  (multiprocessing's name)
        p = _Process(*args, **kwargs)
        p._server_key = self._server_key
        return p


def start(prepare) -> WarmForkServer:
    """A new server, forked now: it runs ``prepare`` while this process goes
    on. Stop it with its ``stop`` once its workers are done."""
    server = WarmForkServer(prepare)
    server.ensure_running()
    return server
