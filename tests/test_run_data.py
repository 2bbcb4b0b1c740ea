"""Per-run tables: every value reads back exactly as written, and a bad file is named."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pgn.experiments import run_data

FINITE = st.floats(allow_nan=False, allow_infinity=False)


@settings(derandomize=True, max_examples=60)
@given(st.lists(st.tuples(FINITE, st.integers(-(10**12), 10**12), st.booleans(),
                          st.one_of(st.none(), FINITE)), min_size=1, max_size=6))  # fmt: skip
def test_records_round_trip_bit_for_bit(rows):
    records = [
        {"name": f'run {i}, "q"', "rep": n, "flag": b, "value": x, "maybe": y}
        for i, (x, n, b, y) in enumerate(rows)
    ]
    back = run_data.read_text(run_data.dumps(records))
    assert back == records
    assert all(math.copysign(1, a["value"]) == math.copysign(1, b["value"])
               for a, b in zip(back, records, strict=True))  # fmt: skip


def test_ints_and_floats_in_one_column_are_floats_and_mixed_types_are_refused():
    back = run_data.read_text(run_data.dumps([{"x": 1}, {"x": 2.5}]))
    assert back == [{"x": 1.0}, {"x": 2.5}] and isinstance(back[0]["x"], float)
    with pytest.raises(ValueError, match="'x' mixes types"):
        run_data.dumps([{"x": "a"}, {"x": 2.5}])
    with pytest.raises(ValueError, match="keys"):
        run_data.dumps([{"x": 1}, {"y": 2}])


def test_a_file_with_a_short_line_or_an_untyped_column_is_named(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("a:int,b:float\n1,2.0\n3\n")
    with pytest.raises(ValueError, match="line 3 has 1 cells, not 2"):
        run_data.read(path)
    path.write_text("a,b:float\n1,2.0\n")
    with pytest.raises(ValueError, match="column 'a' has no known type"):
        run_data.read(path)
