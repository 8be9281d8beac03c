"""Reports for every objective: the square trace/log-det spec and compare-objectives run, report, verify
and export; the report's index.html is checked in a real headless browser (Chromium from the operating
system's packages, driven by playwright's Python package; skipped with the reason when either is missing)."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest

from sensorsched._internal.cli import main
from sensorsched._internal.report import write_report
from sensorsched.record import read_records

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = next((p for p in (shutil.which("chromium"), "/usr/bin/chromium", shutil.which("chromium-browser"))
                 if p and Path(p).exists()), None)


def _run(spec: str, out: Path, trials: int) -> dict:
    assert main(["run", str(ROOT / spec), "--out", str(out), "--trials", str(trials), "--executor", "serial",
                 "--no-progress", "-q"]) == 0
    rep = write_report(out)
    assert main(["verify", str(out)]) == 0
    assert main(["export", str(out)]) == 0
    return rep


@pytest.fixture(scope="module")
def square(tmp_path_factory):
    out = tmp_path_factory.mktemp("square") / "out"
    return out, _run("specs/examples/square-objectives.yaml", out, 2)


@pytest.fixture(scope="module")
def compare(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare") / "out"
    return out, _run("specs/examples/compare-objectives.yaml", out, 2)


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("which", [pytest.param("square", marks=pytest.mark.slow), "compare"])
def test_every_objective_has_tables_and_figures(which, request):
    out, rep = request.getfixturevalue(which)
    objectives = {"square": {"trace", "log-det"}, "compare": {"spectral-radius", "trace", "log-det"}}[which]
    summary = _csv(out / "report" / "summary.csv")
    assert {r["objective"] for r in summary} == objectives
    # keyed by every group key: no two rows share (sweep, scheduler, plan objective, evaluator, objective)
    keys = [(r["sweep"], r["scheduler"], r["plan_objective"], r["evaluator"], r["objective"]) for r in summary]
    assert len(keys) == len(set(keys))
    norm = _csv(out / "report" / "normalised.csv")
    assert {r["objective"] for r in norm} == objectives and all(r["reference"] == "knockdown (bound)" for r in norm)
    # knockdown's schedule planned for an objective stays below its own bound on it (normalised <= 0)
    own = [r for r in norm if r["scheduler"] == "knockdown" and r["plan_objective"] == r["objective"]]
    assert own and all(float(r["max"]) <= 1e-7 for r in own)
    rob = _csv(out / "report" / "robustness.csv")
    assert {r["objective"] for r in rob} == objectives
    names = {f.name for f in rep["figures"]}
    for o in objectives:
        assert {f"boxplot-{o}.png", f"boxplot-{o}.svg", f"boxplot-{o}.pdf"} <= names
    assert "scenario.png" in names
    if which == "square":
        assert {"sweep-vehicle.v_max-trace.png", "sweep-vehicle.v_max-log-det-normalised.png"} <= names
        assert (out / "report" / "scenario.svg").stat().st_size < 200_000  # compact enough to inline


def test_figures_are_300_dpi(compare):
    from PIL import Image

    out, _ = compare
    with Image.open(out / "report" / "boxplot-trace.png") as im:
        dpi = im.info.get("dpi", (0, 0))
        assert round(dpi[0]) == 300 and im.size[0] > 1000


@pytest.mark.slow
def test_a_refusal_in_one_trial_leaves_a_failure_row_and_the_rest(tmp_path, monkeypatch):
    """On the square spec: knockdown refuses one trial (as when a point has 2 sensing intervals)."""
    from sensorsched import PlanningError
    from sensorsched._internal.registry import get_registry

    cls = get_registry().get("scheduler", "knockdown")
    plan = cls.plan

    def refusing(self, problem, objective):
        if problem.W_diag.max() == max_w[0]:
            raise PlanningError("knockdown: point 7 has 2 sensing intervals")
        return plan(self, problem, objective)

    from sensorsched._internal.resolve import resolve
    from sensorsched._internal.spec import load_spec

    spec = load_spec(ROOT / "specs/examples/square-objectives.yaml", trials=2,
                     overrides=["sweep.vehicle.v_max=[20]", "evaluation.method=simulate"])
    exp = resolve(spec)
    max_w = [exp.points[0].problem(1).W_diag.max()]
    monkeypatch.setattr(cls, "plan", refusing)
    main_rc = main(["run", str(ROOT / "specs/examples/square-objectives.yaml"), "--trials", "2", "--out",
                    str(tmp_path / "o"), "--executor", "serial", "--no-progress", "-q", "--set",
                    "sweep.vehicle.v_max=[20]", "--set", "evaluation.method=simulate"])
    assert main_rc == 0
    rows = _csv(tmp_path / "o" / "results.csv")
    failed = [r for r in rows if r["error"]]
    # knockdown refuses trial 1 for both objectives; periodic-riccati, which starts from knockdown's plan,
    # reports the same refusal; nothing else fails
    assert {("1", "knockdown", "trace"), ("1", "knockdown", "log-det")} <= {
        (r["trial"], r["scheduler"], r["plan_objective"]) for r in failed}
    assert all(r["trial"] == "1" and r["scheduler"] in ("knockdown", "periodic-riccati") for r in failed)
    assert all("point 7 has 2 sensing intervals" in r["error"] for r in failed)
    # every other schedule of both trials has its rows
    have = {(r["trial"], r["scheduler"]) for r in rows if r["value"]}
    failed_schedules = {(r["trial"], r["scheduler"]) for r in failed}
    everything = {(t, s) for t in "01" for s in ("constant", "first-order", "knockdown", "periodic-riccati")}
    assert have == everything - failed_schedules and ("0", "knockdown") in have
    rec = list(read_records(tmp_path / "o" / "trials.jsonl"))[1]
    assert [f.message for f in rec.failures] == [r["error"] for r in failed]
    assert main(["verify", str(tmp_path / "o")]) == 0
    rep = write_report(tmp_path / "o")
    assert rep["failures"] and rep["failures"][0]["failed_trials"] == 1
    assert (tmp_path / "o" / "report" / "failures.csv").exists()


@pytest.mark.skipif(CHROMIUM is None, reason="no Chromium: install Debian's chromium (apt-get install chromium); "
                    ".ci/run does")
@pytest.mark.parametrize("which", [pytest.param("square", marks=pytest.mark.slow), "compare"])
def test_the_report_page_in_a_real_browser(which, request):
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright's Python package is not installed")
    out, _ = request.getfixturevalue(which)
    page_file = out / "report" / "index.html"
    summary_rows = len(_csv(out / "report" / "summary.csv"))
    errors: list[str] = []
    args = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync"]
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=args)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("request", lambda r: errors.append(f"request {r.url}") if not r.url.startswith(("file:", "data:"))
                    else None)
            page.goto(page_file.as_uri())
            page.wait_for_load_state("load")
            figures = page.eval_on_selector_all(
                "figure img", "els => els.map(e => [e.complete, e.naturalWidth, e.getBoundingClientRect().width,"
                " e.getBoundingClientRect().height])")
            assert figures and all(done and nw > 0 and w > 0 and h > 0 for done, nw, w, h in figures), figures
            shown = page.eval_on_selector_all("#table-summary tbody tr", "els => els.length")
            assert shown == summary_rows
            # the tables sort on a click: the first click sorts the median column ascending
            col = page.eval_on_selector_all("#table-summary thead th", "els => els.map(e => e.textContent)")
            k = col.index("median")
            page.click(f"#table-summary thead th:nth-child({k + 1})")
            values = page.eval_on_selector_all(f"#table-summary tbody td:nth-child({k + 1})",
                                               "els => els.map(e => parseFloat(e.getAttribute('data-v')))")
            finite = [v for v in values if v == v]
            assert finite == sorted(finite)
            page.screenshot(path=str(out / "report" / "page.png"), full_page=False)
        finally:
            browser.close()
    assert not errors, errors
