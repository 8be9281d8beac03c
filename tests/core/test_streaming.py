"""The records kept as trials.jsonl, trials.jsonl.gz or only in the store, read by verify, report and export alike;
a lazy Results; the store-first export writes the bytes the in-memory one did; Parquet and a DuckDB query."""

from __future__ import annotations

import gzip
import json
import shutil
import sqlite3
from pathlib import Path

import pytest

from sensorsched._internal.cli import main
from sensorsched._internal.experiment import run
from sensorsched._internal.report import check_run_directory, load_run
from sensorsched._internal.results import ResultStore, all_columns, read_results_csv, rows_to_csv
from sensorsched._internal.spec import load_spec
from sensorsched.record import pack, read_records, unpack

ROOT = Path(__file__).resolve().parents[2]
CONST = ROOT / "specs/examples/constant.yaml"
FAST = ["evaluation.duration=200", "evaluation.window=60", "evaluation.initial_positions=[0.0, 9.0]"]

ARGS = ["run", str(CONST), "--trials", "3", "--no-progress", "-q", "--executor", "serial",
        *sum((["--set", o] for o in FAST + ["sweep={points.count: [3, 5]}"]), [])]


@pytest.fixture(scope="module")
def jsonl(tmp_path_factory):
    out = tmp_path_factory.mktemp("jsonl") / "out"
    assert main([*ARGS, "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("form", ["gz", "store"])
def test_every_reader_takes_every_form_of_the_records(tmp_path, jsonl, form, capsys):
    out = tmp_path / form
    assert main([*ARGS, "--out", str(out), "--records", form]) == 0
    assert (out / "results.csv").read_bytes() == (jsonl / "results.csv").read_bytes()
    assert not (out / "trials.jsonl").exists()
    lines = (jsonl / "trials.jsonl").read_text().splitlines(keepends=True)
    if form == "gz":
        assert gzip.decompress((out / "trials.jsonl.gz").read_bytes()).decode() == "".join(lines)
    else:
        assert not (out / "trials.jsonl.gz").exists()
    assert [r.model_dump() for r in read_records(out)] == [r.model_dump() for r in read_records(jsonl)]
    capsys.readouterr()
    assert main(["verify", str(out)]) == 0
    assert f"{2 * 3 * 2} result(s) re-computed from the records, 0 differ" in capsys.readouterr().out
    # the report reads what it draws through check_run_directory and load_run: the same from every form
    # (the report itself is drawn from a store by the faulty-run test below)
    check_run_directory(out)
    got_rows, got_records = load_run(out)
    assert got_rows == read_results_csv(jsonl / "results.csv")
    assert [r.model_dump() for r in got_records] == [r.model_dump() for r in read_records(jsonl)]
    assert main(["export", str(out)]) == 0
    assert len((out / "export" / "index.csv").read_text().splitlines()) == 1 + 2 * 3


def test_switching_forms_leaves_one_source_of_records(tmp_path, jsonl):
    out = tmp_path / "o"
    assert main([*ARGS, "--out", str(out), "--records", "gz"]) == 0
    assert main([*ARGS, "--out", str(out)]) == 0  # resumed with nothing to run: exported again, as jsonl
    assert (out / "trials.jsonl").read_bytes() == (jsonl / "trials.jsonl").read_bytes()
    assert not (out / "trials.jsonl.gz").exists()
    assert main([*ARGS, "--out", str(out), "--records", "store"]) == 0
    assert not (out / "trials.jsonl").exists()
    assert len(list(read_records(out))) == 6


def test_a_store_of_more_trials_exports_and_reads_only_the_run_s(tmp_path, jsonl):
    out = tmp_path / "o"
    more = [a if a != "3" else "5" for a in ARGS]
    assert main([*more, "--out", str(out), "--records", "store"]) == 0
    assert len(list(read_records(out))) == 10
    assert main([*ARGS, "--out", str(out), "--records", "store"]) == 0  # --trials 3 of the 5 stored
    assert (out / "results.csv").read_bytes() == (jsonl / "results.csv").read_bytes()
    assert [r.trial for r in read_records(out)] == [0, 1, 2, 0, 1, 2]


def test_the_streamed_export_writes_the_in_memory_bytes_for_stores_old_and_new(tmp_path):
    spec = load_spec(CONST, trials=4, overrides=FAST)
    res = run(spec, out=tmp_path / "new", executor="serial", progress=False)
    rows = [r for _, _, text, _ in ResultStore(tmp_path / "new", spec.store_digest()).iter_trials()
            for r in json.loads(text)]
    assert (tmp_path / "new" / "results.csv").read_text() == rows_to_csv(rows, all_columns(rows))
    # a store written before records were packed holds their text: read and exported alike
    old = ResultStore(tmp_path / "old", spec.store_digest())
    new = ResultStore(tmp_path / "new", spec.store_digest())
    old.add_encoded([(s, t, r, unpack(rec)) for s, t, r, rec in new.iter_trials()])
    for form in ("jsonl", "gz"):
        old.export(records=form)
    old.close()
    assert (tmp_path / "old" / "results.csv").read_bytes() == (tmp_path / "new" / "results.csv").read_bytes()
    assert gzip.decompress((tmp_path / "old" / "trials.jsonl.gz").read_bytes()).decode() == \
        "".join(t + "\n" for t in res.record_texts)
    assert unpack(pack('{"a": 1}')) == '{"a": 1}' and pack("x") == pack("x")


def test_a_lazy_results_reads_the_directory(tmp_path, jsonl):
    spec = load_spec(CONST, trials=3, overrides=FAST + ["sweep={points.count: [3, 5]}"])
    res = run(spec, out=tmp_path / "lazy", executor="serial", progress=False, lazy=True)
    assert res.lazy and res._rows is None
    assert (res.n_rows, res.n_records, res.n_failures) == (2 * 3 * 2, 6, 0)
    eager = run(spec, out=tmp_path / "eager", executor="serial", progress=False)
    assert not eager.lazy
    assert [r["value"] for r in res.iter_rows()] == [r["value"] for r in eager.rows]
    assert [r.trial for r in res.iter_records()] == [r.trial for r in eager.records]
    assert res.rows == eager.rows and res.record_texts == eager.record_texts
    assert res.summary() == eager.summary()


def test_parquet_streams_in_row_groups_and_duckdb_queries_it(tmp_path, monkeypatch):
    pq = pytest.importorskip("pyarrow.parquet")
    from sensorsched._internal import results

    monkeypatch.setattr(results, "PARQUET_BATCH", 5)
    out = tmp_path / "p"
    assert main([*ARGS, "--out", str(out), "--parquet"]) == 0
    f = pq.ParquetFile(out / "results.parquet")
    assert f.metadata.num_rows == 12 and f.metadata.num_row_groups >= 2
    assert str(f.schema_arrow.field("value").type) == "double" and str(f.schema_arrow.field("trial").type) == "int64"
    duckdb = pytest.importorskip("duckdb")
    # the query of the user guide: median value per sweep point and scheduler
    got = duckdb.sql(f"""
        SELECT sweep, scheduler, count(*) AS n, median(value) AS median
        FROM '{out}/results.parquet'
        GROUP BY sweep, scheduler ORDER BY sweep, scheduler""").fetchall()
    rows = results.read_results_csv(out / "results.csv")
    import statistics

    want = sorted({(r["sweep"], r["scheduler"]) for r in rows})
    assert [(s, k) for s, k, _, _ in got] == want
    for s, k, n, med in got:
        values = [r["value"] for r in rows if (r["sweep"], r["scheduler"]) == (s, k)]
        assert n == len(values) and med == pytest.approx(statistics.median(values), rel=1e-12)


FAULTS = ROOT / "specs/examples/faults.yaml"
#: faults.yaml made small: two trials, two fixed schedules (one with a margin), the closed-loop policy, two faults
FAULTY = ["run", str(FAULTS), "--trials", "2", "--no-progress", "-q", "--executor", "serial",
          *sum((["--set", o] for o in [
              "evaluation.repeats=2", "evaluation.duration=300", "evaluation.window=100",
              "schedulers=[{type: constant, segments: 200}, {type: knockdown, segments: 200, margin: 1, "
              "label: knockdown-m1}, {type: threshold-policy, segments: 200}]",
              "evaluation.faults=[{type: dropout, p: 0.2}, {type: speed-error, gust: 0.1, correlation_time: 60.0, "
              "hold: 10.0, label: gust}]"]), [])]


@pytest.mark.slow
def test_faulty_and_closed_loop_runs_stream_and_read_back_in_every_form(tmp_path, capsys):
    outs = {form: tmp_path / form for form in ("jsonl", "gz", "store")}
    base = outs["jsonl"]
    assert main([*FAULTY, "--out", str(base)]) == 0
    for form in ("gz", "store"):  # the same store exported again in the other forms (nothing left to run)
        shutil.copytree(base, outs[form])
        assert main([*FAULTY, "--out", str(outs[form]), "--records", form]) == 0
        assert not (outs[form] / "trials.jsonl").exists()
    # the streamed export writes what the whole-table export wrote: the columns in first-seen order
    with sqlite3.connect(base / "store.sqlite") as con:
        rows = [r for (text,) in con.execute("SELECT rows FROM trials ORDER BY sweep_index, trial")
                for r in json.loads(text)]
    text = (base / "results.csv").read_text()
    assert text == rows_to_csv(rows, all_columns(rows))
    header = text.splitlines()[0].split(",")
    assert header[-2:] == ["fault", "repeat"]
    # per trial: 3 schedules x (1 fault-free + 2 faults x 2 repeats) rows
    assert len(rows) == 2 * 3 * (1 + 2 * 2)
    assert {r["fault"] for r in rows if "fault" in r} == {"dropout p=0.2", "gust"}
    assert sorted({r["repeat"] for r in rows if r.get("fault")}) == [0, 1]
    records = [r.model_dump() for r in read_records(base)]
    # every faulty run and every fault-free closed-loop run is recorded: per trial 3 x 4 + 1
    assert [len(r["runs"]) for r in records] == [13, 13]
    for form, out in outs.items():
        assert (out / "results.csv").read_bytes() == (base / "results.csv").read_bytes(), form
        assert [r.model_dump() for r in read_records(out)] == records, form
        capsys.readouterr()
        assert main(["verify", str(out)]) == 0, form
        assert f"{len(rows)} result(s) re-computed from the records, 0 differ" in capsys.readouterr().out
        assert main(["export", str(out), *(["--parquet"] if form == "store" else [])]) == 0, form
        assert len((out / "export" / "index.csv").read_text().splitlines()) == 1 + 2 * 3
        # what the report reads, the same from each form (the report itself is drawn once, below)
        got_rows, got_records = load_run(out)
        assert got_rows == read_results_csv(base / "results.csv")
        assert [r.model_dump() for r in got_records] == records, form
    assert main(["report", str(outs["store"]), "-q"]) == 0
    summary = (outs["store"] / "report" / "summary.csv").read_text()
    assert "threshold-policy" in summary and "knockdown-m1" in summary
    pq = pytest.importorskip("pyarrow.parquet")
    table = pq.read_table(outs["store"] / "results.parquet")
    assert str(table.schema.field("fault").type) == "string" and str(table.schema.field("repeat").type) == "int64"
    assert table.column("repeat").to_pylist() == [r.get("repeat") for r in rows]
