"""The bad-input case table: inputs a user can get wrong, each run through the `dexter` command as a
user would run it, and classified by what the user sees.

    .venv/bin/python tests/fuzz/case_table.py [--only CATEGORY ...] [--keep DIR] [--timeout S]

Categories: `cli` (--set values, flows, runners), `config` (TOML files), `mesh` (OBJ and URDF
objects), `out` (run folders), `mcap` (damaged recordings, `--from`), `parquet` (damaged tables and
manifests, `dexter report`), `bts3` and `mit` (damaged real data set files; they need the shared data
sets beside the project). Each case ends as one of:

- `one-line exit 2`: exit status 2 and a single `dexter: error: …` line (argparse's usage lines aside);
- `correct success`: exit 0 where the case says what a success must hold, and it holds;
- `wrong success`: exit 0 anywhere else;
- `traceback or buried`: any other status, a traceback, or an error among other lines;
- `hang`: no end within the timeout.

It prints a row per case that is neither of the first two, then the table per category, and exits
1 when there is such a case. Slow (a few hundred start-ups of the command and a few tiny flows, about
half an hour on one core), so it is not part of the test suite: `test_fuzz_inputs.py` and
`tests/pipeline/test_cli_errors.py` keep the same kinds of input in check on every run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import subprocess
import sys
import tempfile
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

PROJECT = Path(__file__).resolve().parents[2]
DEXTER = Path(sys.executable).parent / "dexter"
SHARED = PROJECT.parent / "shared" / "datasets"
OUTCOMES = ("one-line exit 2", "correct success", "wrong success", "traceback or buried", "hang")
TINY = ["--set", "trials=1", "--set", "batch_size=1"]


@dataclass
class Case:
    category: str
    name: str
    argv: list[str]  # after `dexter`
    holds: Callable[[], bool] | None = None  # what a success must hold; None: it must be refused
    prepare: Callable[[], None] = lambda: None


@dataclass
class Table:
    work: Path
    cases: list[Case] = field(default_factory=list)
    serial: int = 0

    def folder(self, category: str) -> Path:
        self.serial += 1
        path = self.work / category / f"{self.serial:03d}"
        path.mkdir(parents=True)
        return path

    def add(self, category: str, name: str, argv: list[str], holds=None, prepare=lambda: None) -> None:
        self.cases.append(Case(category, name, argv, holds, prepare))


def run(argv: list[str], timeout: float) -> subprocess.CompletedProcess | None:
    try:
        return subprocess.run([str(DEXTER), *argv], capture_output=True, text=True, timeout=timeout, cwd=PROJECT)
    except subprocess.TimeoutExpired:
        return None


def outcome(case: Case, done: subprocess.CompletedProcess | None) -> str:
    if done is None:
        return "hang"
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    while lines and (lines[0].startswith("usage:") or lines[0].startswith(" ")):
        lines.pop(0)  # argparse's usage block before its own error line
    if done.returncode == 2:
        clean = len(lines) == 1 and "Traceback" not in done.stderr and lines[0].startswith("dexter")
        return "one-line exit 2" if clean and "error:" in lines[0] else "traceback or buried"
    if done.returncode == 0:
        return "correct success" if case.holds is not None and case.holds() else "wrong success"
    return "traceback or buried"


# --- cases -------------------------------------------------------------------------------------

def cli_cases(table: Table) -> None:
    from pipeline.configs import PushSimConfig

    def numeric_keys(cls, prefix=""):
        for f in dataclasses.fields(cls):
            value = getattr(cls(), f.name)
            if dataclasses.is_dataclass(value):
                yield from numeric_keys(type(value), f"{prefix}{f.name}.")
            elif isinstance(value, (int, float)) and not isinstance(value, bool):
                yield prefix + f.name

    for key in numeric_keys(PushSimConfig):
        for value in ("nan", "-inf", "1e300", "-1e300", '"x"'):
            out = table.folder("cli")
            tiny = [] if key in ("trials", "batch_size") else TINY
            table.add("cli", f"push-sim {key}={value}", ["run", "push-sim", "--quiet", "--out", str(out / "run"),
                                                        *tiny, "--set", f"{key}={value}"])
    for flow, override in (("push-sim", "object=polyflap:nan"), ("push-sim", "object=polyflap:1e9"),
                           ("push-sim", "object=nothing"), ("push-sim", "family=bogus"),
                           ("push-sim", "trials=1000000000000"), ("push-sim", "bogus=1"), ("push-sim", "world=3"),
                           ("push-sim", "trials=[1,2]"), ("push-sim", "trials"), ("push-sim", "camera_trials=-5"),
                           ("push-exp1", "trials=[1]"), ("push-exp1", "trials=[9,10000000000]"),
                           ("push-exp1", "folds=1"), ("push-exp1", "predictors=[bogus]"),
                           ("push-exp3", "test_trials=0"), ("push-ablation", "variants=[bogus]"),
                           ("push-self-extend", "new=[nothing.obj]"), ("grasp-sim", "scales=[nan]"),
                           ("grasp-sim", "per_class=-1"), ("grasp-sim", "objects=[nothing]"),
                           ("grasp-sim", "world.object_friction=50"), ("track-exp", "trackers=[bogus]"),
                           ("push-real", "path=/nonexistent"), ("grasp-real", "path=/nonexistent")):
        out = table.folder("cli")
        table.add("cli", f"{flow} {override}", ["run", flow, "--quiet", "--out", str(out / "run"), "--set", override])
    for argv in (["run", "nothing"], ["run", "push-sim", "--runner", "bogus"], ["run", "push-sim", "--workers", "0"],
                 ["run", "track"], ["run", "push-sim", "--from", "/nonexistent"], ["report", "/nonexistent"],
                 ["view", "/nonexistent"], ["bench", "nothing"]):
        table.add("cli", " ".join(argv), argv)


def config_cases(table: Table) -> None:
    texts = {"a syntax error": "trials = \n", "an unknown key": "bogus = 1\n", "a wrong type": 'trials = "many"\n',
             "a section as a value": "world = 3\n", "an unknown key in a section": "[world]\nbogus = 1\n",
             "a value as a section": "[trials]\nx = 1\n", "binary junk": "\x00\x01\x02\xff",
             "a nan": "[world]\nground_friction = nan\n"}
    for name, text in texts.items():
        folder = table.folder("config")
        path = folder / "config.toml"
        path.write_bytes(text.encode("latin-1"))
        table.add("config", name, ["run", "push-sim", "--quiet", "--config", str(path), "--out", str(folder / "run")])
    folder = table.folder("config")
    table.add("config", "a missing file", ["run", "push-sim", "--config", str(folder / "none.toml")])
    table.add("config", "a folder", ["run", "push-sim", "--config", str(folder)])
    empty = table.folder("config")
    (empty / "config.toml").write_text("")
    table.add("config", "an empty file (the defaults)", ["run", "push-sim", "--quiet", "--config",
                                                         str(empty / "config.toml"), *TINY, "--out", str(empty / "run")],
              holds=lambda: (empty / "run" / "manifest.json").is_file())


CUBE = ("v -0.03 -0.03 -0.03\nv 0.03 -0.03 -0.03\nv 0.03 0.03 -0.03\nv -0.03 0.03 -0.03\n"
        "v -0.03 -0.03 0.03\nv 0.03 -0.03 0.03\nv 0.03 0.03 0.03\nv -0.03 0.03 0.03\n"
        "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n")


INERTIA = '<inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/>'


def urdf(mesh: str = "cube.obj", inertial: str = f'<inertial><mass value="0.2"/>{INERTIA}</inertial>',
         links: int = 1, scale: str = "1 1 1") -> str:
    link = (f'<link name="l{{}}">{inertial}<visual><geometry><mesh filename="{mesh}" scale="{scale}"/></geometry>'
            '</visual></link>')
    return "<robot name='r'>" + "".join(link.format(i) for i in range(links)) + "</robot>"


def mesh_cases(table: Table) -> None:
    objs = {"a nan vertex": CUBE.replace("v 0.03 0.03 0.03", "v nan 0.03 0.03"),
            "2-coordinate vertices": CUBE.replace("v 0.03 0.03 0.03", "v 0.03 0.03"),
            "a flat mesh": "v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 4\n",
            "a face past the vertices": CUBE + "f 1 2 99\n", "an empty file": "",
            "1e30 coordinates": CUBE.replace("0.03", "1e30"), "no faces": "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n",
            "binary junk": "\x00\xff\x10" * 50, "an inf vertex": CUBE.replace("v -0.03 0.03 0.03", "v inf 0.03 0.03")}
    for name, text in objs.items():
        folder = table.folder("mesh")
        (folder / "object.obj").write_bytes(text.encode("latin-1"))
        table.add("mesh", f"OBJ: {name}", ["run", "push-sim", "--quiet", *TINY, "--set",
                                           f"object={folder / 'object.obj'}", "--out", str(folder / "run")])
    urdfs = {"broken XML": "<robot><link name='a'>", "two links": urdf(links=2), "no mesh": "<robot><link name='a'/></robot>",
             "<mass/> without a value": urdf(inertial=f"<inertial><mass/>{INERTIA}</inertial>"),
             "a negative mass": urdf(inertial=f'<inertial><mass value="-1"/>{INERTIA}</inertial>'),
             "an inertial without a mass": urdf(inertial=f"<inertial>{INERTIA}</inertial>"),
             "an inertial without an inertia": urdf(inertial='<inertial><mass value="0.2"/></inertial>'),
             "no inertial": urdf(inertial=""),
             "a nan inertia": urdf(inertial=f'<inertial><mass value="0.2"/>{INERTIA.replace("1e-4", "nan", 1)}'
                                            '</inertial>'),
             "a centre of mass outside the mesh": urdf(inertial=f'<inertial><origin xyz="1 0 0"/><mass value="0.2"/>'
                                                               f'{INERTIA}</inertial>'),
             "a missing mesh file": urdf(mesh="none.obj"), "a 2-number scale": urdf(scale="1 1")}
    for name, text in urdfs.items():
        folder = table.folder("mesh")
        (folder / "cube.obj").write_text(CUBE)
        (folder / "object.urdf").write_text(text)
        table.add("mesh", f"URDF: {name}", ["run", "push-sim", "--quiet", *TINY, "--set",
                                            f"object={folder / 'object.urdf'}", "--out", str(folder / "run")])
    folder = table.folder("mesh")
    (folder / "cube.obj").write_text(CUBE)
    (folder / "object.urdf").write_text(urdf())
    table.add("mesh", "URDF: a good cube", ["run", "push-sim", "--quiet", *TINY, "--set",
                                            f"object={folder / 'object.urdf'}", "--out", str(folder / "run")],
              holds=lambda: (folder / "run" / "tables" / "push_steps.parquet").is_file())


def out_cases(table: Table, good: Path) -> None:
    folder = table.folder("out")
    (folder / "file").write_text("x")
    (folder / "foreign").mkdir()
    (folder / "foreign" / "notes.txt").write_text("someone's notes")
    for name, out in (("--out at a file", folder / "file"), ("--out under a file", folder / "file" / "run"),
                      ("--out in /proc", Path("/proc/dexter-run")), ("--out into a folder of other files",
                                                                     folder / "foreign")):
        table.add("out", name, ["run", "push-sim", "--quiet", *TINY, "--out", str(out)])
    table.add("out", "--out into another run's folder", ["run", "push-sim", "--quiet", *TINY, "--out", str(good)])
    table.add("out", "--resume with another config", ["run", "push-sim", "--quiet", *TINY, "--set", "seed=9",
                                                       "--out", str(good), "--resume"])
    table.add("out", "--overwrite with --from inside it", ["run", "push-sim", "--quiet", "--from", str(good),
                                                           "--out", str(good), "--overwrite"])
    table.add("out", "--resume and --overwrite", ["run", "push-sim", "--out", str(good), "--resume", "--overwrite"])
    again = table.folder("out") / "run"
    table.add("out", "--overwrite of a run folder", ["run", "push-sim", "--quiet", *TINY, "--out", str(again),
                                                     "--overwrite"],
              holds=lambda: (again / "manifest.json").is_file() and not (again / "stale.txt").exists(),
              prepare=lambda: (shutil.copytree(good, again, copy_function=shutil.copy),
                               (again / "stale.txt").write_text("old")))


def _damaged(data: bytes, kind: str) -> bytes:
    half = len(data) // 2
    return {"truncated to half": data[:half], "truncated to 8 bytes": data[:8],
            "a byte flipped in the middle": data[:half] + bytes([data[half] ^ 0xFF]) + data[half + 1:],
            "a byte flipped near the end": data[:-40] + bytes([data[-40] ^ 0xFF]) + data[-39:],
            "its magic zeroed": b"\x00" * 8 + data[8:], "junk appended": data + bytes(range(256)),
            "empty": b"", "text": b"not a recording\n"}[kind]


DAMAGES = ("truncated to half", "truncated to 8 bytes", "a byte flipped in the middle", "a byte flipped near the end",
           "its magic zeroed", "junk appended", "empty", "text")


def _rewritten_mcap(source: Path, target: Path, drop_topic: str | None = None, break_plan: bool = False) -> None:
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(source, "rb") as handle, open(target, "wb") as out:
        reader, writer = make_reader(handle), Writer(out)
        writer.start()
        schemas, channels = {}, {}
        for schema, channel, message in reader.iter_messages():
            if channel.topic == drop_topic:
                continue
            if schema is not None and schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding,
                                                               schemas.get(channel.schema_id, 0))
            data = message.data
            if break_plan and channel.topic == "/push/plan":
                plan = json.loads(data)
                plan.pop(next(iter(plan)))
                data = json.dumps(plan).encode()
            writer.add_message(channels[channel.id], message.log_time, data, message.publish_time)
        writer.finish()


def mcap_cases(table: Table, good: Path) -> None:
    recording = next((good / "episodes").glob("*.mcap"))
    clean = (good / "tables" / "push_steps.parquet").read_bytes()

    def add(name: str, write: Callable[[Path], None], may_succeed: bool = False) -> None:
        folder = table.folder("mcap")
        (folder / "from" / "episodes").mkdir(parents=True)
        write(folder / "from" / "episodes" / recording.name)
        out = folder / "out"
        same = (lambda: (out / "tables" / "push_steps.parquet").read_bytes() == clean) if may_succeed else None
        table.add("mcap", name, ["run", "push-sim", "--quiet", "--from", str(folder / "from"), "--out", str(out)],
                  holds=same)

    for kind in DAMAGES:
        add(kind, lambda path, kind=kind: path.write_bytes(_damaged(recording.read_bytes(), kind)), may_succeed=True)
    add("a channel dropped (/object/pose)", lambda path: _rewritten_mcap(recording, path, drop_topic="/object/pose"))
    add("a plan message missing a field", lambda path: _rewritten_mcap(recording, path, break_plan=True))
    add("a folder named like a recording", lambda path: path.mkdir())


def parquet_cases(table: Table, good: Path) -> None:
    def add(name: str, damage: Callable[[Path], None]) -> None:
        folder = table.folder("parquet") / "run"
        shutil.copytree(good, folder, copy_function=shutil.copy)  # copies: the good run's files are the cache's
        for path in folder.rglob("*"):
            if path.is_file():
                path.chmod(0o644)
        damage(folder)
        table.add("parquet", name, ["report", str(folder)])

    trials = "tables/trials.parquet"
    for kind in DAMAGES:
        add(f"trials table {kind}", lambda run, kind=kind: (run / trials).write_bytes(
            _damaged((run / trials).read_bytes(), kind)))

    def rewrite(run: Path, change: Callable[[pa.Table], pa.Table]) -> None:
        pq.write_table(change(pq.read_table(run / trials)), run / trials)

    add("trials table without a column", lambda run: rewrite(run, lambda t: t.drop_columns(["moved"])))
    add("trials table with a column of another type", lambda run: rewrite(run, lambda t: t.set_column(
        t.schema.get_field_index("travel"), "travel", pa.array([str(v) for v in t["travel"].to_pylist()]))))
    add("trials table with a value edited, its schema intact", lambda run: rewrite(run, lambda t: t.set_column(
        t.schema.get_field_index("moved"), pa.field("moved", pa.bool_()), pa.array([False] * len(t)))))
    add("trials table with no rows", lambda run: rewrite(run, lambda t: t.slice(0, 0)))
    add("trials table deleted", lambda run: (run / trials).unlink())
    for name, text in (("manifest {}", "{}"), ("manifest []", "[]"), ("manifest not JSON", "{"),
                       ("manifest stages a list", None)):
        def damage(run: Path, text=text) -> None:
            if text is None:
                manifest = json.loads((run / "manifest.json").read_text())
                manifest["stages"] = list(manifest["stages"])
                text = json.dumps(manifest)
            (run / "manifest.json").write_text(text)
        add(name, damage)


def add_import_case(table: Table, category: str, flow: str, source: Path, name: str,
                    damage: Callable[[Path], None], *settings: str, holds: Callable[[Path], bool] | None = None,
                    out: Path | None = None) -> None:
    """A case of import `flow` on a copy of the data set `source`, damaged by `damage`; `holds`
    judges a success by its run folder."""
    folder = table.folder(category)
    shutil.copytree(source, folder / "data")
    damage(folder / "data")
    out = out or folder / "out"
    table.add(category, name, ["run", flow, "--quiet", "--set", f"path={folder / 'data'}",
                               *[a for s in settings for a in ("--set", s)], "--out", str(out)],
              holds=(lambda: holds(out)) if holds else None)


def imported(out: Path) -> bool:
    return (out / "manifest.json").is_file()


def bts3_cases(table: Table) -> None:
    down = "biotac-palmdown-grasps.csv"

    def add(name: str, damage: Callable[[Path], None], *settings: str, holds=None) -> None:
        add_import_case(table, "bts3", "import-bts3", SHARED / "bts3", name, damage, *settings, holds=holds)

    def lines(path: Path) -> list[str]:
        return path.read_text().splitlines(keepends=True)

    add("palm-down file cut mid-row", lambda d: (d / down).write_text((d / down).read_text()[:200_000]))

    def first_half(data: Path) -> None:
        rows = lines(data / down)
        (data / down).write_text("".join(rows[:len(rows) // 2]))

    add("palm-down file cut at a row boundary", first_half)
    add("palm-down file with its header only", lambda d: (d / down).write_text(lines(d / down)[0]))
    add("palm-down file without the slipped column", lambda d: (d / down).write_text(
        "".join(",".join(c for i, c in enumerate(line.rstrip("\n").split(",")) if i != 1) + "\n"
                for line in lines(d / down))))

    def word_for_a_number(data: Path) -> None:
        rows = lines(data / down)
        cells = rows[5].split(",")
        cells[3] = "abc"
        rows[5] = ",".join(cells)
        (data / down).write_text("".join(rows))

    add("palm-down file with a word for a number", word_for_a_number)
    add("palm-down file empty", lambda d: (d / down).write_text(""))
    add("palm-down file binary junk", lambda d: (d / down).write_bytes(bytes(range(256)) * 40))
    add("palm-down file missing", lambda d: (d / down).unlink())
    add("palm-down file junk, skip_bad", lambda d: (d / down).write_bytes(b"\x00junk"), "skip_bad=true", holds=imported)
    add("palm-down file cut at a row boundary, partial", first_half, "partial=true", holds=imported)


def mit_cases(table: Table) -> None:
    source = SHARED / "mit-push-abs"
    first = sorted((source / "train").glob("*.h5"))[0].name
    reference = table.folder("mit") / "out"  # the undamaged import, the first case
    steps = "tables/push_steps.parquet"

    def as_imported(out: Path) -> bool:
        """The same tables as the undamaged import: the damage hit bytes the import does not read."""
        return (out / steps).is_file() and (out / steps).read_bytes() == (reference / steps).read_bytes()

    def add(name: str, damage: Callable[[Path], None], *settings: str, holds=None, out: Path | None = None) -> None:
        add_import_case(table, "mit", "import-mit-push", source, name, damage, *settings, holds=holds, out=out)

    add("undamaged", lambda d: None, holds=lambda out: (out / steps).is_file(), out=reference)
    for kind in ("truncated to half", "truncated to 8 bytes", "a byte flipped in the middle", "empty", "text"):
        add(f"a push file {kind}", lambda d, kind=kind: (d / "train" / first).write_bytes(
            _damaged((d / "train" / first).read_bytes(), kind)), holds=as_imported)
    add("a shape's mesh missing", lambda d: (d / "obj" / "ellip1.obj").unlink())
    add("a push file of an unknown shape", lambda d: shutil.copy(d / "train" / first,
                                                                 d / "train" / first.replace("ellip1", "nothing")))
    add("a push file truncated, skip_bad", lambda d: (d / "train" / first).write_bytes(b"junk"), "skip_bad=true",
        holds=imported)


# --- main --------------------------------------------------------------------------------------

def good_run(work: Path) -> Path:
    """A tiny push-sim run whose files the damage cases copy."""
    out = work / "good"
    done = run(["run", "push-sim", "--quiet", "--set", "trials=2", "--set", "batch_size=2", "--out", str(out)], 600)
    if done is None or done.returncode != 0:
        sys.exit(f"the undamaged run failed: {done.stderr if done else 'timeout'}")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    categories = ("cli", "config", "mesh", "out", "mcap", "parquet", "bts3", "mit")
    parser.add_argument("--only", nargs="+", choices=categories, default=list(categories))
    parser.add_argument("--keep", type=Path, help="build the cases in this folder and keep it")
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds before a case counts as a hang")
    args = parser.parse_args(argv)
    work = args.keep or Path(tempfile.mkdtemp(prefix="dexter-cases-"))
    work.mkdir(parents=True, exist_ok=True)
    table = Table(work)
    needs_good = {"out", "mcap", "parquet"} & set(args.only)
    good = good_run(work) if needs_good else None
    builders = {"cli": cli_cases, "config": config_cases, "mesh": mesh_cases, "out": lambda t: out_cases(t, good),
                "mcap": lambda t: mcap_cases(t, good), "parquet": lambda t: parquet_cases(t, good),
                "bts3": bts3_cases, "mit": mit_cases}
    for category in args.only:
        if category in ("bts3", "mit") and not SHARED.is_dir():
            print(f"{category}: skipped, the shared data sets are not beside the project")
            continue
        builders[category](table)
    counts: dict[str, Counter] = {}
    for number, case in enumerate(table.cases, 1):
        case.prepare()
        done = run(case.argv, args.timeout)
        result = outcome(case, done)
        counts.setdefault(case.category, Counter())[result] += 1
        print(f"[{number}/{len(table.cases)}] {case.category}: {case.name}: {result}", file=sys.stderr, flush=True)
        if result not in OUTCOMES[:2]:
            said = " / ".join(done.stderr.strip().splitlines()[-3:]) if done is not None else ""
            print(f"{case.category} | {case.name} | {result} | dexter {' '.join(case.argv)} | exit "
                  f"{done.returncode if done is not None else '-'}: {said}")
    print("\n| category | inputs tried | " + " | ".join(OUTCOMES) + " |")
    print("|---" * (len(OUTCOMES) + 2) + "|")
    for category, counter in counts.items():
        print(f"| {category} | {sum(counter.values())} | " + " | ".join(str(counter[o]) for o in OUTCOMES) + " |")
    total = sum(counts.values(), Counter())
    print(f"| all | {sum(total.values())} | " + " | ".join(str(total[o]) for o in OUTCOMES) + " |")
    if args.keep is None:
        shutil.rmtree(work, ignore_errors=True)
    return 0 if all(total[o] == 0 for o in OUTCOMES[2:]) else 1


if __name__ == "__main__":
    sys.exit(main())
