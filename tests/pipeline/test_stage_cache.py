"""A stage's cache object: reused while its completion marker is intact, computed again when the
marker is damaged (it vouches for the outputs, so a damaged one vouches for nothing)."""

import json

import pytest

from pipeline.stage import StageCall, execute, object_dir

CALLS: list[str] = []


def write_probe(out_dir, inputs, *, text):
    """A stage that records that it ran."""
    CALLS.append(text)
    (out_dir / "probe.txt").write_text(text)
    return {"length": len(text)}


@pytest.mark.parametrize("damage", [lambda text: text[:20], lambda text: "[]",
                                    lambda text: text.replace("probe.txt", "other.txt").replace('"k', '"x')])
def test_a_damaged_completion_marker_is_computed_again_not_trusted(tmp_path, damage):
    CALLS.clear()
    call = StageCall("probe", f"{__name__}:write_probe", {"text": "abc"}, {}, "k" * 64)
    first = execute(call, str(tmp_path))
    assert "reused" not in first and CALLS == ["abc"]
    assert execute(call, str(tmp_path))["reused"] and CALLS == ["abc"]  # intact: served, not run again
    marker = object_dir(tmp_path, call) / ".complete.json"
    marker.write_text(damage(marker.read_text()))
    again = execute(call, str(tmp_path))
    assert "reused" not in again and CALLS == ["abc", "abc"]
    assert again["files"] == first["files"] and json.loads(marker.read_text())["key"] == call.key
