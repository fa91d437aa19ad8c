import contextlib
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from pipeline import cli
from pipeline.cli import main
from pipeline.flows import FLOWS
from stages.common.rerun_log import Recording


def test_flows_lists_every_flow_with_its_help(capsys):
    assert main(["flows"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == sorted(FLOWS)
    assert all(len(line.split()) > 3 for line in lines)


def test_sigterm_stops_a_run_as_ctrl_c_does(capsys, monkeypatch):
    # A batch scheduler ends a job with SIGTERM; the run must stop cleanly, not be killed mid-write.
    monkeypatch.setattr(cli, "_flows", lambda args: os.kill(os.getpid(), signal.SIGTERM) or 0)
    before = signal.getsignal(signal.SIGTERM)
    assert main(["flows"]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGTERM) is before  # the caller's handler is back


@pytest.mark.parametrize("verb", ["flows", "run", "report", "view", "serve", "bench"])
def test_every_verb_has_help(verb, capsys):
    with pytest.raises(SystemExit) as exit:
        main([verb, "--help"])
    assert exit.value.code == 0
    assert "usage: dexter" in capsys.readouterr().out


def test_view_prints_each_recording_and_how_to_open_it(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with Recording(tmp_path / "run" / "rerun" / "extract.rrd", "dexter", "test") as rec:
        rec.set_time(0, 0.0)
        rec.scalar("metrics/x", 1.0)
    assert main(["view", str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    assert "extract.rrd" in out and "no display" in out


def test_view_of_a_folder_without_recordings_exits_2(tmp_path, capsys):
    assert main(["view", str(tmp_path)]) == 2
    assert "rerun" in capsys.readouterr().err


def test_serve_without_a_server_says_what_to_start(capsys, monkeypatch):
    monkeypatch.delenv("PREFECT_API_URL", raising=False)
    assert main(["serve", "demo", "--cron", "0 3 * * *"]) == 2
    assert "prefect server start" in capsys.readouterr().err


def test_a_killed_run_leaves_no_server_holding_its_output(tmp_path):
    command = [str(Path(sys.executable).parent / "dexter"), "run", "push-sim", "--out", str(tmp_path / "run"), "--quiet",
               "--set", "trials=40", "--set", "batch_size=1"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=os.environ.copy())
    deadline = time.monotonic() + 120
    while not list((tmp_path / "run" / "tables").glob("*")) and not (tmp_path / "run" / "episodes").exists():
        assert time.monotonic() < deadline and process.poll() is None
        time.sleep(0.1)
    time.sleep(2.0)  # the server is up once the run folder is
    process.kill()  # dexter alone, as `kill -9 PID` does: not its process group
    process.wait()
    done = threading.Event()
    reader = threading.Thread(target=lambda: (process.stdout.read(), done.set()), daemon=True)
    reader.start()
    assert done.wait(timeout=30), "something dexter started still holds its output open"


def _children(pid: int) -> list[str]:
    """The command lines of a process's children (Linux /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            if int(stat.read_text().rsplit(")", 1)[1].split()[1]) == pid:
                found.append((stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode())
        except (OSError, ValueError, IndexError):
            continue
    return found


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc")
def test_a_run_killed_while_its_server_starts_leaves_no_server(tmp_path):
    """Killed after the server is launched but before it answers its health check."""
    command = [str(Path(sys.executable).parent / "dexter"), "run", "push-sim", "--out", str(tmp_path / "run"), "--quiet",
               "--set", "trials=1"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=os.environ.copy())
    deadline = time.monotonic() + 120
    while not any("uvicorn" in line for line in _children(process.pid)):
        assert time.monotonic() < deadline and process.poll() is None
        time.sleep(0.01)
    time.sleep(0.5)  # the guard is launched right after the server
    process.kill()
    process.wait()
    done = threading.Event()
    reader = threading.Thread(target=lambda: (process.stdout.read(), done.set()), daemon=True)
    reader.start()
    assert done.wait(timeout=30), "the server dexter was starting still holds its output open"


def test_a_dask_run_keeps_its_schedulers_log_off_the_console_unless_verbose(tmp_path):
    def output(*flags):
        command = [str(Path(sys.executable).parent / "dexter"), "run", "push-sim", "--set", "trials=1", "--quiet",
                   "--runner", "dask", "--workers", "1", "--out", str(tmp_path / "-".join(("run",) + flags)), *flags]
        done = subprocess.run(command, capture_output=True, text=True, env=os.environ.copy(), timeout=300)
        assert done.returncode == 0, done.stderr
        return done.stdout + done.stderr

    with contextlib.closing(socket.socket()) as dask_default_port:  # as when a notebook's cluster holds it
        with contextlib.suppress(OSError):
            dask_default_port.bind(("127.0.0.1", 8787))
            dask_default_port.listen()
        quiet = output()
    assert "distributed" not in quiet and len(quiet.strip().splitlines()) == 2  # the run line and the report line
    assert "distributed.scheduler" in output("--verbose")
