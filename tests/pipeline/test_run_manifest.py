"""The manifest lists every stage as soon as it is placed, so a run that stops says what it finished."""

import json

import pytest

from pipeline.home import configure_prefect

configure_prefect()  # Prefect's state in the test home, before Prefect is imported

from prefect import flow  # noqa: E402

from pipeline.run import RunContext  # noqa: E402


def finishes(out_dir, inputs, *, index):
    (out_dir / "tables").mkdir(parents=True)
    (out_dir / "tables" / f"part-{index}.txt").write_text(str(index))
    return {"index": index}


def fails(out_dir, inputs):
    raise RuntimeError("this stage fails")


@flow
def two_then_a_failure(out: str) -> None:
    ctx = RunContext("test", out, {}, "local", show_progress=False)
    handles = [ctx.submit(f"finishes[{index}]", finishes, {"index": index}) for index in range(2)]
    ctx.wait([*handles, ctx.submit("fails", fails)])


def test_a_failed_stage_leaves_the_stages_before_it_in_the_manifest(tmp_path):
    with pytest.raises(RuntimeError, match="this stage fails"):
        two_then_a_failure(str(tmp_path / "run"))
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert list(manifest["stages"]) == ["finishes[0]", "finishes[1]"]
    assert manifest["stages"]["finishes[1]"]["outputs"] == ["tables/part-1.txt"]
    assert (tmp_path / "run" / "tables" / "part-1.txt").read_text() == "1"
