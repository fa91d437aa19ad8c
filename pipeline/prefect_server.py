"""The flow's temporary Prefect server: started before the flow, shared with local Dask workers,
and never outliving the process that started it.

Prefect starts a server process for a flow run when no `PREFECT_API_URL` is set. It holds the
caller's stdout and stderr, so after a `kill -9` of `dexter` it would live on and keep a pipe
reading dexter's output open for ever. Each server started here gets a small guard process, from
the moment it is launched, that ends it as soon as its parent is gone.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys

# The guard: poll the parent (a zombie counts as gone) and the server; end the server when the
# parent is gone, SIGTERM first, then SIGKILL.
_GUARD = """
import os, signal, sys, time
parent, server = int(sys.argv[1]), int(sys.argv[2])
def alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False
    except OSError:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True
while alive(server):
    if not alive(parent):
        os.kill(server, signal.SIGTERM)
        for _ in range(50):
            if not alive(server):
                sys.exit(0)
            time.sleep(0.1)
        os.kill(server, signal.SIGKILL)
        sys.exit(0)
    time.sleep(0.5)
"""


@contextlib.contextmanager
def flow_server(runner: str):
    """Start (once per process) the server the flow's client uses, guarded; with a local Dask
    cluster, put its address in the environment its worker processes inherit, so that they
    report to it instead of each starting a server of its own (38 s instead of 20 s for a small
    run on 2 workers). A server the user runs (`PREFECT_API_URL`) is used as it is."""
    if os.environ.get("PREFECT_API_URL"):
        yield
        return
    from prefect.server.api.server import SubprocessASGIServer

    server = SubprocessASGIServer()  # the one the flow's own client uses
    if not server.running:
        guarded = _guard_every_launch(server)
        server.start()
        if not guarded:
            _guard(server.server_process.pid)
    if runner != "dask":
        yield
        return
    os.environ["PREFECT_API_URL"] = server.api_url
    try:
        yield
    finally:
        del os.environ["PREFECT_API_URL"]


def _guard_every_launch(server) -> bool:
    """Guard each server process as it is launched, not once it answers: `start` waits seconds
    for the server's health check (and relaunches it on a taken port), and a `kill -9` in that
    wait would otherwise leave it unguarded. Prefect names no public hook for the launch, so its
    launcher is wrapped on this one object. False when this Prefect has no such launcher: then
    the caller guards the server once `start` returns."""
    launch = getattr(server, "_run_uvicorn_command", None)
    if launch is None:
        return False

    def guarded_launch():
        process = launch()
        _guard(process.pid)
        return process

    server._run_uvicorn_command = guarded_launch
    return True


def _guard(server_pid: int) -> None:
    subprocess.Popen([sys.executable, "-c", _GUARD, str(os.getpid()), str(server_pid)], stdin=subprocess.DEVNULL,
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True, close_fds=True)
