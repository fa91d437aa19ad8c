"""Atomic file writes: a reader never sees a half-written file, a failed write leaves the old one."""

import os
import re
import secrets
import socket
from pathlib import Path
from typing import BinaryIO

# A temporary's name says who writes it: .TARGET.HOST-PID-RANDOM.tmp
_TEMPORARY = re.compile(r"^\..+\.(?P<host>[^.]+)-(?P<pid>\d+)-[0-9a-f]+\.tmp$")


def temporary_beside(path: Path) -> Path:
    """A hidden, unique name in `path`'s folder for a file that is to replace `path`, naming this
    host and process, so that `sweep_temporaries` can tell a killed writer's leftovers."""
    return path.with_name(f".{path.name}.{_host()}-{os.getpid()}-{secrets.token_hex(4)}.tmp")


def sweep_temporaries(folder: Path) -> int:
    """Remove the temporaries under `folder` whose writer on this host has died (a killed run);
    returns how many. Another host's, and a live process's, are left alone."""
    host, swept = _host(), 0
    for path in Path(folder).rglob(".*.tmp"):
        owner = _TEMPORARY.match(path.name)
        if owner and owner["host"] == host and not process_alive(int(owner["pid"])) and path.is_file():
            path.unlink(missing_ok=True)
            swept += 1
    return swept


def _host() -> str:
    return socket.gethostname().replace(".", "_")


def process_alive(pid: int) -> bool:
    """Whether a process of this id runs on this host (one of another user counts as alive)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class AtomicFile:
    """A temporary file beside ``path`` that takes its place only on :meth:`commit`.

    The temporary file is in the same folder so that ``os.replace`` is an atomic rename; it is hidden
    (leading dot) so globs over the folder do not pick it up. Its permissions follow the umask, as an
    ordinary ``open`` would.

    Args:
        path: the file to write. Its folder is created if missing.

    Attributes:
        path: the target file.
        file: the open temporary file, binary, write-only.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._temp = temporary_beside(self.path)
        fd = os.open(self._temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        self.file: BinaryIO = os.fdopen(fd, "wb")
        self._done = False

    def commit(self) -> None:
        """Makes the written bytes durable and moves them to ``path``; on failure, discards them."""
        try:
            self.file.flush()
            os.fsync(self.file.fileno())
            self.file.close()
            os.replace(self._temp, self.path)
        except BaseException:
            self.discard()
            raise
        self._done = True
        folder = os.open(self.path.parent, os.O_RDONLY)
        try:
            os.fsync(folder)
        finally:
            os.close(folder)

    def discard(self) -> None:
        """Removes the temporary file and leaves ``path`` as it was; does nothing after :meth:`commit`."""
        if self._done:
            return
        self._done = True
        self.file.close()
        self._temp.unlink(missing_ok=True)

    def __enter__(self) -> "AtomicFile":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()
