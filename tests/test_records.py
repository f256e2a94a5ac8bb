"""The records' parts (records.py): the latest record of an id wins in every reader —
the streamed specs, the columnar table, single look-ups and the status counts — whether
or not some id ran twice."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from pathbench.results.records import Record, RecordStore
from pathbench.results.store import ResultsDir


def _rec(jid: str, k: float, status: str = "ok", **kw) -> Record:
    fields = {"steps": 10, "wall_s": 0.01, "axes": {"tracker.k": k},
              "spec": {"tracker": {"k": k}}, "metrics": {"rms_cte": k / 10}, **kw}  # fmt: skip
    return Record(jid, status, **fields)


def test_the_latest_record_wins_in_every_reader(tmp_path):
    store = RecordStore(tmp_path)
    for part in range(3):  # three parts of four ids
        for i in range(4):
            store.add(_rec(f"id{part}{i}", float(part * 4 + i)))
        store.flush()
    ids = [f"id{p}{i}" for p in range(3) for i in range(4)]
    # unique ids: streamed a part at a time, each id once
    got = dict(store.specs(ids[::-1]))
    assert len(got) == 12 and got["id12"] == {"tracker": {"k": 6.0}}
    assert store._index == {}  # no index was built for it
    assert dict(store.specs(["id00", "nope"])) == {"id00": {"tracker": {"k": 0.0}}}
    # a rerun of id12 (a later part) and one still in the buffer (not yet written)
    store.add(_rec("id12", 99.0, status="diverged"))
    store.flush()
    store.add(_rec("id20", 77.0))
    got = dict(store.specs(ids))
    assert got["id12"] == {"tracker": {"k": 99.0}} and got["id20"] == {"tracker": {"k": 77.0}}
    assert sum(1 for j, _ in store.specs(ids) if j == "id12") == 1
    store.flush()
    tbl = store.table(["status", "m:rms_cte"]).to_pandas().set_index("id")
    assert len(tbl) == 12 and tbl.loc["id12", "status"] == "diverged"
    assert math.isclose(tbl.loc["id12", "m:rms_cte"], 9.9)
    assert store.get("id12").spec == {"tracker": {"k": 99.0}}
    res = ResultsDir(tmp_path)
    assert dict(res.status_counts(ids)) == {"ok": 11, "diverged": 1}
    assert dict(res.status_counts(["id12", "id12", "nope"])) == {"diverged": 1}
    # any Parquet reader sees every record: the two rerun ids twice
    assert len(pd.read_parquet(tmp_path / "records")) == 14


def test_numpy_values_in_a_record_are_written_as_plain_json(tmp_path):
    store = RecordStore(tmp_path)
    rec = _rec("a", 1.0, axes={"seed": np.int64(3), "tracker.k": np.float64(1.5)},
               spec={"points": np.array([[0.0, 1.0]])})  # fmt: skip
    store.add(rec)
    store.flush()
    back = RecordStore(tmp_path).get("a")
    assert back.axes == {"seed": 3, "tracker.k": 1.5}
    assert back.spec == {"points": [[0.0, 1.0]]}
