"""`dexter bench --against`: each speed beside the same row's in a saved run."""

import pytest

from pipeline.bench import against, load_saved, save_rows
from schemas.errors import InputError


def test_speeds_are_set_beside_the_matching_rows_of_a_saved_run(tmp_path):
    saved = tmp_path / "before.json"
    save_rows(saved, {"track-fps": [{"tracker": "static", "particles": 100, "fps": 150.0},
                                    {"tracker": "static", "particles": 400, "fps": 25.0}]})
    rows = [{"tracker": "static", "particles": 100, "fps": 360.0}, {"tracker": "learned", "particles": 100, "fps": 90.0}]
    compared = against("track-fps", rows, load_saved(saved))
    assert compared[0]["fps before"] == 150.0 and compared[0]["x before"] == pytest.approx(2.4)
    assert "x before" not in compared[1]  # the saved run had no such row
    assert against("kde-bandwidth", rows, load_saved(saved)) == rows  # no speed figure to compare


def test_an_unreadable_saved_run_is_named(tmp_path):
    broken = tmp_path / "before.json"
    broken.write_text("{not json")
    with pytest.raises(InputError, match="cannot read saved figures") as error:
        load_saved(broken)
    assert error.value.field == "--against"
