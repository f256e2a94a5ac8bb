"""One strict JSON encoder (issue 27/28): what pathbench writes, a strict reader reads.

Python's ``json.loads`` accepts the bare ``NaN`` and ``Infinity`` tokens that DuckDB, Spark
and ``jq`` reject; ``parse_constant`` makes it strict.
"""

from __future__ import annotations

import doctest
import json
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from pathbench.core import jsonio


def strict(text: str) -> object:
    def refuse(token: str) -> None:
        raise ValueError(f"not JSON: {token}")

    return json.loads(text, parse_constant=refuse)


def test_the_doctests():
    assert doctest.testmod(jsonio).failed == 0


def test_nan_and_inf_become_null_everywhere_and_numpy_values_are_plain():
    obj = {"m": {"a": math.nan, "b": [math.inf, -math.inf, 1.0]}, "n": np.float64(2.5),
           "v": np.array([1.0, np.nan]), "i": np.int64(4)}  # fmt: skip
    text = jsonio.dumps(obj)
    assert strict(text) == {"m": {"a": None, "b": [None, None, 1.0]}, "n": 2.5,
                            "v": [1.0, None], "i": 4}  # fmt: skip
    with pytest.raises(ValueError):
        strict(json.dumps({"a": math.nan}))  # the reader does refuse what json wrote before


def test_ordinary_documents_are_written_as_json_writes_them():
    """Job ids hash this text: a spec without NaN must give the same bytes as before."""
    spec = {"tracker": {"name": "stanley", "params": {"k": 2.5}}, "speed_kmh": 20, "a": [1, 2]}
    assert jsonio.dumps(spec, compact=True) == json.dumps(
        spec, sort_keys=True, separators=(",", ":"), allow_nan=True
    )


def test_a_results_folder_is_strict_json_throughout(tmp_path: Path):
    """Regression (issue 27/28): records' spec and axes columns were written with bare NaN.
    A record with NaN in its spec and metrics, then the whole folder read strictly."""
    from pathbench.results.records import Record, RecordStore

    store = RecordStore(tmp_path)
    store.add(Record("abc", "ok", code="x", metrics={"rms_cte": math.nan},
                     axes={"tracker": "stanley", "gain": math.inf},
                     spec={"tracker": {"params": {"k": math.nan}}}))  # fmt: skip
    store.flush()
    parts = sorted((tmp_path / "records").glob("*.parquet"))
    assert parts
    for part in parts:
        tbl = pq.read_table(part)
        for col in ("axes", "spec"):
            for text in tbl.column(col).to_pylist():
                strict(text)
        assert math.isnan(tbl.column("m:rms_cte")[0].as_py())  # metrics stay NaN in Parquet
