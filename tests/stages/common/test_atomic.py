import os
import subprocess
import sys

import pytest

from stages.common.atomic import AtomicFile, sweep_temporaries, temporary_beside


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "table.parquet"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with AtomicFile(target) as out:
            out.file.write(b"half")
            raise RuntimeError("killed mid-write")
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["table.parquet"]


def test_sweep_removes_only_the_temporaries_of_writers_that_died(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead_pid = int(dead.stdout)
    (tmp_path / "tables").mkdir()
    mine = temporary_beside(tmp_path / "tables" / "a.parquet")
    mine.write_bytes(b"being written")
    left = mine.with_name(mine.name.replace(f"-{os.getpid()}-", f"-{dead_pid}-"))
    left.write_bytes(b"a killed run's")
    elsewhere = tmp_path / ".b.parquet.otherhost-1-00ff.tmp"
    elsewhere.write_bytes(b"another host's")
    foreign = tmp_path / ".c.tmp"  # not a name Dexter gives: not its to remove
    foreign.write_bytes(b"")
    assert sweep_temporaries(tmp_path) == 1
    assert not left.exists() and mine.exists() and elsewhere.exists() and foreign.exists()
