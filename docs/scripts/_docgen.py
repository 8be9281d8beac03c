"""What the generated method pages share: run a spec, digest its tables, format numbers, write or check a page.

The scripts that import this (``acceleration.py``, ``teams.py``, ``process_models.py``) each run their
example specs into ``out/docs/NAME`` (an interrupted run resumes; a finished one is only re-exported) and
reduce the runs' ``results.csv`` and ``trials.jsonl`` to a *digest*: per sweep point, trial and scheduler
the values of every evaluator and what the trial record says of the schedule (bound, cycle time, dwell
counts, ...). The digest is written to ``docs/scripts/data/NAME.json`` and the page and its figures are
rendered from the digest alone, so every number of a page comes from the two tables.

Command line (every page script):

- no option: run the specs (or resume them), write the digest, the page and its figures;
- ``--fresh``: delete the runs first (a finished run is otherwise only re-exported, even if the code has
  changed since);
- ``--trials N``: every spec reduced to N trials per sweep point (the page says so);
- ``--from-data``: render from the committed digest without running anything;
- ``--check``: write nothing; exit 1 when the page (and, after a run, the digest) differs from what would
  be written;
- ``--spot``: re-run trial 0 of a few sweep points of every spec with the code as it is now (a few seconds)
  and exit 1 when any of its digest entries differs from the committed digest's; with ``--from-data
  --check`` this is what ``tests/test_generated_docs.py`` runs.
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import os
import shutil
import sys
import tempfile
import textwrap
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[2]
SPECS = ROOT / "specs" / "examples"
DATA = ROOT / "docs" / "scripts" / "data"
FIGURES = ROOT / "docs" / "figures"
OBJECTIVE = "spectral-radius"
os.environ.setdefault("SENSORSCHED_PLUGINS", "builtin")


# --- the digest ------------------------------------------------------------------------------------------
@dataclass
class Entry:
    """One schedule of one trial: its rows' values and what its record says.

    ``exact``: the exact evaluator's value (the worst case over every sampling phase), ``simulate``: the
    time-domain values, one per initial position (``inf`` when unbounded); both None / empty for a
    schedule without such rows. ``exact_cycle``: the cycle time the exact evaluator used (padded to whole
    sampling periods; for a team the team's common period). The rest is the schedule's record:
    ``bound`` (for the flown trajectory), ``bound_planned`` (the plan's own, before limiting), the flown
    ``cycle_time`` (s), the dwell counts, whether it flies v_max everywhere (``full_speed``), per vehicle
    the start (m) and cycle time (s), and the cycle of the time-optimal trajectory below the plan before
    the scheduler padded it (``cycle_time_unpadded``, s, from its diagnostics; None where it says none).
    ``error``: the failure message of a failure row.
    """

    sweep: str
    trial: int
    label: str
    exact: float | None = None
    simulate: list[float] = field(default_factory=list)
    exact_cycle: float | None = None
    bound: float | None = None
    bound_planned: float | None = None
    cycle_time: float | None = None
    dwell: list[int] | None = None
    full_speed: bool = False
    starts: list[float] | None = None
    vehicle_cycles: list[float] | None = None
    error: str | None = None
    cycle_time_unpadded: float | None = None

    @property
    def key(self) -> tuple[str, int, str]:
        return self.sweep, self.trial, self.label


@dataclass
class TrialInfo:
    """What a page uses of a trial's scenario: the points' W (diagonal, per second), drift A (diagonal,
    per second; zeros for the random walk), the length (m) of each point's sensing region on the first
    vehicle's path, the points' arc positions (m; None for a point placed by coordinates) and, per point,
    the vehicles whose paths see it."""

    sweep: str
    trial: int
    W: list[float]
    A: list[float] | None
    regions: list[float]
    positions: list[float | None]
    seen_by: list[list[int]]


def _round(x: Any) -> Any:
    """Floats to 10 significant figures (the pages show at most 4 and compare to 1e-9; the digest stays
    small)."""
    if isinstance(x, float):
        return x if not math.isfinite(x) else float(f"{x:.10g}")
    if isinstance(x, list):
        return [_round(v) for v in x]
    if isinstance(x, dict):
        return {k: _round(v) for k, v in x.items()}
    return x


def _diag(m: Any) -> list[float]:
    a = np.asarray(m, dtype=float)
    return (np.diag(a) if a.ndim == 2 else a).astype(float).tolist()


def _value(x: Any) -> float | None:
    if x is None or x == "":
        return None
    return float(x)


def digest_run(directory: Path, trial_info: bool = True, objective: str = OBJECTIVE) -> dict[str, Any]:
    """The digest of a finished run directory (fault-free rows of ``objective`` only, the spectral radius
    unless the source says otherwise; without ``trial_info`` no table of the trials' scenarios)."""
    from sensorsched._internal.report import load_run

    rows, records = load_run(directory)
    resolved = yaml.safe_load((directory / "spec.resolved.yaml").read_text())
    spec = resolved["spec"]
    entries: dict[tuple[str, int, str], Entry] = {}

    def entry(sweep: str, trial: int, label: str) -> Entry:
        k = (sweep, int(trial), label)
        if k not in entries:
            entries[k] = Entry(sweep, int(trial), label)
        return entries[k]

    for r in rows:
        if r.get("fault") or (r.get("objective") and r["objective"] != objective):
            continue
        e = entry(r["sweep"], r["trial"], r["scheduler"])
        if r.get("error"):
            e.error = " ".join(str(r["error"]).split())
            continue
        v = _value(r.get("value"))
        if r["evaluator"] == "exact":
            e.exact, e.exact_cycle = v, _value(r.get("cycle_time"))
        elif r["evaluator"] == "simulate" and v is not None:
            e.simulate.append(v)
    trials = []
    v_max = float(spec["scenario"]["vehicle"]["v_max"])
    sweep = _sweep_settings(spec)
    order = {label: i for i, label in enumerate(sweep)}
    for rec in sorted(records, key=lambda r: (order.get(r.sweep, len(order)), r.trial)):
        A = rec.A
        regions = [sum((b - a) % rec.path_length for a, b in p.intervals) for p in rec.points]
        seen = [[v for v, ivs in enumerate(p.intervals_by_vehicle or [p.intervals]) if ivs] for p in rec.points]
        if trial_info:
            trials.append(asdict(TrialInfo(rec.sweep, rec.trial, _diag(rec.W), _diag(A) if A is not None else None,
                                           regions, [p.position for p in rec.points], seen)))
        for s in rec.schedules:
            e = entry(rec.sweep, rec.trial, s.scheduler)
            e.bound, e.bound_planned, e.cycle_time = s.bound, s.bound_planned, s.cycle_time
            e.dwell = list(s.dwell) if s.dwell is not None else None
            e.full_speed = bool(np.allclose(np.asarray(s.alpha) * v_max, 1.0, rtol=1e-9))
            unpadded = s.diagnostics.get("cycle_time_unpadded")
            e.cycle_time_unpadded = float(unpadded) if isinstance(unpadded, (int, float)) else None
            if s.vehicles and len(s.vehicles) > 1:
                lengths = rec.path_lengths or [rec.path_length] * len(s.vehicles)
                e.starts = [float(v.start) for v in s.vehicles]
                e.vehicle_cycles = [_vehicle_cycle(v, L) for v, L in zip(s.vehicles, lengths, strict=True)]
    labels = list(dict.fromkeys(s.get("label") or s["type"] for s in spec["schedulers"]))
    ranked = sorted(entries.values(), key=lambda e: (order.get(e.sweep, len(order)), e.trial,
                                                     labels.index(e.label) if e.label in labels else len(labels)))
    return _round({"spec": spec, "sweep": sweep, "trials": columns(trials),
                   "entries": columns([asdict(e) for e in ranked])})


def columns(dicts: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Dicts with the same keys as one table: ``{"fields": [...], "rows": [[...], ...]}``."""
    fields = list(dicts[0]) if dicts else []
    return {"fields": fields, "rows": [[d[f] for f in fields] for d in dicts]}


def dicts(tab: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The inverse of :func:`columns`."""
    return [dict(zip(tab["fields"], row, strict=True)) for row in tab["rows"]]


def dump(data: Any, indent: str = "") -> str:
    """``data`` as JSON with every table row on its own line (readable diffs), else compact."""
    if isinstance(data, dict) and "rows" in data and "fields" in data:
        rows = (",\n" + indent + " ").join(json.dumps(r, separators=(",", ":")) for r in data["rows"])
        return (f'{{"fields":{json.dumps(data["fields"], separators=(",", ":"))},"rows":[\n{indent} {rows}]}}'
                if data["rows"] else json.dumps(data, separators=(",", ":")))
    if isinstance(data, dict) and indent.count(" ") < 4:
        inner = indent + " "
        items = (",\n" + inner).join(f"{json.dumps(k)}:{dump(v, inner)}" for k, v in data.items())
        return "{\n" + inner + items + "}"
    return json.dumps(data, separators=(",", ":"))


def _vehicle_cycle(v: Any, length: float) -> float:
    """The cycle time (s) of one vehicle of a schedule record (on a path of ``length`` m): its trajectory's,
    else its profile's."""
    from sensorsched.profile import VelocityProfile
    from sensorsched.trajectory import Trajectory

    if getattr(v, "scurve", None) is not None:
        from sensorsched.scurve import SCurve

        return float(SCurve.from_record(v.scurve.model_dump(), length).cycle_time)
    if v.trajectory:
        return float(Trajectory.from_knots(v.trajectory, length).cycle_time)
    return float(VelocityProfile(np.asarray(v.alpha, dtype=float), length).cycle_time)


def _sweep_settings(spec: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    from sensorsched._internal.report import sweep_values

    return sweep_values(dict(spec)) or {"base": {}}


@dataclass
class Run:
    """One run's digest, with the look-ups the pages make."""

    name: str
    spec: dict[str, Any]
    sweep: dict[str, dict[str, Any]]
    entries: list[Entry]
    trial_info: list[TrialInfo]

    @classmethod
    def from_digest(cls, name: str, d: Mapping[str, Any]) -> Run:
        return cls(name, d["spec"], d["sweep"], [Entry(**e) for e in dicts(d["entries"])],
                   [TrialInfo(**t) for t in dicts(d["trials"])])

    @property
    def trials(self) -> int:
        return int(self.spec["trials"])

    def labels(self) -> list[str]:
        """The scheduler labels, in the spec's order."""
        return list(dict.fromkeys(e.label for e in self.entries))

    def entry(self, sweep: str, trial: int, label: str) -> Entry | None:
        return next((e for e in self.entries if e.key == (sweep, trial, label)), None)

    def schedules(self, sweep: str, label: str) -> list[Entry]:
        """The entries of one label at one sweep point that have a schedule, in trial order."""
        return sorted((e for e in self.entries if e.sweep == sweep and e.label == label and e.error is None),
                      key=lambda e: e.trial)

    def values(self, sweep: str, label: str, evaluator: str) -> list[float]:
        """Every value of one schedule: one per trial for ``exact``, one per trial and initial position for
        ``simulate``; failures left out."""
        out: list[float] = []
        for e in self.schedules(sweep, label):
            if evaluator == "exact" and e.exact is not None:
                out.append(e.exact)
            elif evaluator == "simulate":
                out.extend(e.simulate)
        return out

    def per_trial(self, sweep: str, label: str, evaluator: str = "exact") -> dict[int, float]:
        """Per trial, the value of one schedule: the exact value, or the worst over the initial positions."""
        out = {}
        for e in self.schedules(sweep, label):
            v = e.exact if evaluator == "exact" else (max(e.simulate) if e.simulate else None)
            if v is not None:
                out[e.trial] = v
        return out

    def info(self, sweep: str, trial: int) -> TrialInfo:
        return next(t for t in self.trial_info if (t.sweep, t.trial) == (sweep, trial))

    def failures(self) -> int:
        return sum(1 for e in self.entries if e.error)


# --- running, spot checks and the command line -----------------------------------------------------------
@dataclass(frozen=True)
class Source:
    """One run a page is made of: a spec with ``--set``-style overrides, into ``out/docs/PAGE/NAME``; ``spot``:
    the sweep labels (or ``base``) whose trial 0 ``--spot`` re-runs, and the scheduler labels it keeps
    (None: all; a label must be kept with the settings it has in the spec); ``trial_info``: whether the
    digest keeps the trials' scenarios (a second run of the same scenarios need not)."""

    name: str
    spec: Path
    overrides: tuple[str, ...] = ()
    spot: tuple[str, ...] = ()
    spot_labels: tuple[str, ...] | None = None
    trial_info: bool = True
    objective: str = OBJECTIVE


def run_spec(source: Source, out: Path, *, trials: int | None = None, executor: str | None = None,
             workers: int | None = None, extra: Sequence[str] = ()) -> dict[str, Any]:
    """Run ``source`` into ``out`` (resuming what is there) and return its digest."""
    import sensorsched

    spec = sensorsched.load_spec(source.spec, overrides=[*source.overrides, *extra], trials=trials)
    sensorsched.run(spec, out=out, executor=executor, workers=workers, progress=False, source=str(source.spec))
    print(f"{out}: ran {source.spec.name}", file=sys.stderr)
    return digest_run(out, source.trial_info, source.objective)


def _yaml_flow(x: Any) -> str:
    # keys in their given order: a sweep point's name follows the order of its mapping's keys
    return yaml.safe_dump(x, default_flow_style=True, width=10**6, sort_keys=False).strip()


def spot_check(page: str, sources: Sequence[Source], committed: Mapping[str, Any]) -> list[str]:
    """Re-run trial 0 of each source's spot sweep points and compare its entries with ``committed``
    (:func:`compare_entries`); the differences, one line each (empty: the digest is current)."""
    problems = []
    for src in sources:
        sweeps = committed["runs"][src.name]["sweep"]
        for label in src.spot:
            extra = []
            if label != "base":
                extra.append("sweep=" + _yaml_flow({k: [v] for k, v in sweeps[label].items()}))
            if src.spot_labels is not None:
                kept = [sc for sc in _schedulers(src) if (sc.get("label") or sc["type"]) in src.spot_labels]
                extra.append("schedulers=" + _yaml_flow(kept))
            with tempfile.TemporaryDirectory() as tmp:
                new = run_spec(src, Path(tmp) / "run", trials=1, executor="serial", extra=extra)
            found = compare_entries(new, committed["runs"][src.name])
            problems += [f"{page}/{src.name} {p}" for p in found]
            if not dicts(new["entries"]):
                problems.append(f"{page}/{src.name} {label}: the spot run gave no entries")
    return problems


def compare_entries(new: Mapping[str, Any], old: Mapping[str, Any]) -> list[str]:
    """Every entry of the digest ``new`` against the same (sweep, trial, label) of the digest ``old``:
    numbers to 1e-9 relative, the rest exactly; the differences, one line each. A field the committed
    digest does not have yet (added to :class:`Entry` since) must be None now: anything else is a
    difference (regenerate the page)."""
    old_entries = {(e["sweep"], e["trial"], e["label"]): e for e in dicts(old["entries"])}
    problems = []
    for e in dicts(new["entries"]):
        k = (e["sweep"], e["trial"], e["label"])
        if k not in old_entries:
            problems.append(f"{k}: not in the committed digest")
            continue
        for f, v in e.items():
            was = old_entries[k].get(f)
            if not _same(v, was):
                problems.append(f"{k} {f}: committed {was!r}, now {v!r}")
    return problems


def _schedulers(src: Source) -> list[dict[str, Any]]:
    import sensorsched

    spec = sensorsched.load_spec(src.spec, overrides=list(src.overrides), trials=1)
    return list(spec.model_dump(mode="json")["schedulers"])


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, (int, float)) or isinstance(b, float) and isinstance(a, (int, float)):
        if math.isinf(a) or math.isinf(b) or math.isnan(a) or math.isnan(b):
            return a == b or (math.isnan(a) and math.isnan(b))
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


def parser(doc: str, name: str) -> argparse.ArgumentParser:
    """The command line every page script takes."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "out" / "docs" / name), help="where the runs go")
    ap.add_argument("--trials", type=int, help="reduce every spec to N trials per sweep point")
    ap.add_argument("--doc", help="the page to write or check (default: the committed page)")
    ap.add_argument("--data", help=f"the digest (default: docs/scripts/data/{name}.json)")
    ap.add_argument("--figures", help="where the figures go (default: docs/figures)")
    ap.add_argument("--from-data", action="store_true", help="render from the digest; run nothing")
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 when the page is out of date")
    ap.add_argument("--spot", action="store_true",
                    help="re-run trial 0 of a few sweep points and exit 1 when the digest differs")
    ap.add_argument("--fresh", action="store_true",
                    help="delete the runs in --out first (a finished run is otherwise only re-exported: after a "
                         "change to the code, run with --fresh)")
    ap.add_argument("--executor", choices=["serial", "processes"], help="default: the spec's")
    ap.add_argument("--workers", type=int)
    return ap


Figure = Callable[[Path], None]


def main(doc_string: str, page: str, sources: Sequence[Source],
         render: Callable[[dict[str, Run], dict[str, Any]], tuple[str, dict[str, Figure]]],
         argv: Sequence[str], extra: Callable[[str, Path], Any] | None = None) -> int:
    """The whole command line of a page script: ``render(runs, meta)`` gives the page's text and its
    figures (file name -> drawing function). ``extra(source name, run directory)``, when given, adds to the
    digest what a page needs beyond the entries (e.g. flown speeds from the trial records), as
    ``meta["extra"][source name]``."""
    a = parser(doc_string, page).parse_args(argv)
    doc = Path(a.doc) if a.doc else ROOT / "docs" / f"{page}.md"
    data_file = Path(a.data) if a.data else DATA / f"{page}.json"
    figures = Path(a.figures) if a.figures else FIGURES
    command = f"python docs/scripts/{page.replace('-', '_')}.py"
    if a.from_data or a.spot:
        if not data_file.exists():
            print(f"{data_file}: no digest; run {command}", file=sys.stderr)
            return 1
        data = json.loads(data_file.read_text())
    if not a.from_data:
        if a.fresh:
            for src in sources:
                shutil.rmtree(Path(a.out) / src.name, ignore_errors=True)
        runs_d = {src.name: run_spec(src, Path(a.out) / src.name, trials=a.trials, executor=a.executor,
                                     workers=a.workers) for src in sources}
        data = {"page": page, "command": command, "trials": a.trials, "runs": runs_d}
        if extra is not None:
            data["extra"] = {src.name: _round(extra(src.name, Path(a.out) / src.name)) for src in sources}
    runs = {k: Run.from_digest(k, v) for k, v in data["runs"].items()}
    text, figs = render(runs, {"trials": data.get("trials"), "command": command, "page": page,
                               "extra": data.get("extra", {})})
    text = reflow(text)
    rc = 0
    data_text = dump(data) + "\n"
    if a.check:
        rc |= compare(doc, text, command)
        if not a.from_data:
            rc |= compare(data_file, data_text, command, diff=False)
        missing = [f for f in figs if not (figures / f).exists()]
        if missing:
            print(f"missing figures {missing} in {figures}: run {command}", file=sys.stderr)
            rc |= 1
    else:
        if not a.from_data:
            data_file.parent.mkdir(parents=True, exist_ok=True)
            data_file.write_text(data_text)
        doc.write_text(text)
        figures.mkdir(parents=True, exist_ok=True)
        for fname, draw in figs.items():
            draw(figures / fname)
        print(f"wrote {doc} and {len(figs)} figure(s) in {figures}", file=sys.stderr)
    if a.spot:
        problems = spot_check(page, sources, data)
        for p in problems:
            print(p, file=sys.stderr)
        if problems:
            print(f"{data_file} is not what the code gives now: run {command}", file=sys.stderr)
            rc |= 1
    return rc


def compare(path: Path, text: str, command: str, diff: bool = True) -> int:
    """0 when ``path`` holds ``text``, else 1 (with a short diff on stderr)."""
    current = path.read_text() if path.exists() else ""
    if current == text:
        return 0
    if diff:
        d = difflib.unified_diff(current.splitlines(), text.splitlines(), str(path), "regenerated", lineterm="", n=1)
        print("\n".join(list(d)[:60]), file=sys.stderr)
    print(f"{path} is out of date: run {command}", file=sys.stderr)
    return 1


def reflow(text: str, width: int = 110) -> str:
    """``text`` (Markdown) with its paragraphs and list items re-wrapped to ``width`` columns; code blocks,
    tables, headings and images as they are."""
    out: list[str] = []
    blocks = text.strip("\n").split("\n\n")
    fence = False
    for block in blocks:
        lines = block.split("\n")
        if fence or lines[0].startswith("```"):
            out.append(block)
            fence = (fence ^ (block.count("```") % 2 == 1))
            continue
        if lines[0].startswith(("|", "#", "![")):
            out.append(block)
            continue
        if lines[0].startswith("- "):
            items: list[list[str]] = []
            for ln in lines:
                if ln.startswith("- "):
                    items.append([ln[2:]])
                else:
                    items[-1].append(ln.strip())
            out.append("\n".join(textwrap.fill(" ".join(it), width, initial_indent="- ", subsequent_indent="  ",
                                                break_long_words=False, break_on_hyphens=False) for it in items))
            continue
        out.append(textwrap.fill(" ".join(ln.strip() for ln in lines), width, break_long_words=False,
                                 break_on_hyphens=False))
    return "\n\n".join(out) + "\n"


@dataclass
class BoundTally:
    """A scheduler's values against its bounds over a run: ``simulate`` values counted (``n_sim``), how
    many are above the bound by more than 1e-9 relative (``above``, by up to ``worst`` relative), exact
    values counted (``n_exact``), above the bound (``exact_above``) and equal to it to 1e-9 (``tight``)."""

    n_sim: int = 0
    above: int = 0
    worst: float = 0.0
    n_exact: int = 0
    exact_above: int = 0
    tight: int = 0


def bound_tally(run: Run, scheduler: str = "knockdown") -> BoundTally:
    """:class:`BoundTally` of ``scheduler`` over every sweep point of ``run`` (schedules with a bound)."""
    t = BoundTally()
    for sweep in run.sweep:
        for e in run.schedules(sweep, scheduler):
            if e.bound is None:
                continue
            for v in e.simulate:
                t.n_sim += 1
                if v > e.bound * (1 + 1e-9):
                    t.above += 1
                    t.worst = max(t.worst, (v - e.bound) / e.bound)
            if e.exact is not None:
                t.n_exact += 1
                t.exact_above += e.exact > e.bound * (1 + 1e-9)
                t.tight += math.isclose(e.exact, e.bound, rel_tol=1e-9)
    return t


def failures_text(runs: Sequence[Run]) -> str:
    """A sentence on the failure rows of ``runs`` (each listed when there are any)."""
    fails = [(r.name, e) for r in runs for e in r.entries if e.error]
    if not fails:
        return "No schedule failed to plan or evaluate."
    listed = "; ".join(f"{name} {e.sweep} trial {e.trial} {e.label}: {e.error}" for name, e in fails[:5])
    more = f" and {len(fails) - 5} more" if len(fails) > 5 else ""
    return (f"**{plural(len(fails), 'schedule')} failed to plan or evaluate** (left out of the tables): "
            f"{listed}{more}.")


# --- numbers -----------------------------------------------------------------------------------------------
def finite(values: Iterable[float]) -> np.ndarray:
    a = np.asarray(list(values), dtype=float)
    return a[np.isfinite(a)]


def median(values: Iterable[float | None]) -> float:
    """The median of the finite values (nan when there are none)."""
    f = finite(v for v in values if v is not None)
    return float(np.median(f)) if f.size else math.nan


def unbounded(values: Iterable[float]) -> int:
    return int(sum(1 for v in values if not math.isfinite(v)))


def num(x: float | None, digits: int = 4) -> str:
    """``x`` to ``digits`` significant figures; ``-`` for none or nan, ``inf`` for infinity."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    s = f"{x:#.{digits}g}"  # keeps trailing zeros: 11.00, not 11
    return s[:-1] if s.endswith(".") else s


def fixed(x: float | None, decimals: int = 2, sign: bool = False) -> str:
    """``x`` with ``decimals`` decimals (``+`` for positive numbers with ``sign``); ``-`` for none or nan."""
    if x is None or math.isnan(x):
        return "-"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    s = f"{x:+.{decimals}f}" if sign else f"{x:.{decimals}f}"
    return s.replace("-0." + "0" * decimals, "0." + "0" * decimals).replace("+0." + "0" * decimals,
                                                                          "0." + "0" * decimals)


def pct(new: float, old: float) -> float:
    """100 (new - old) / old, %."""
    return 100.0 * (new - old) / old if old and math.isfinite(old) and math.isfinite(new) else math.nan


def lower(a: float, b: float, rel: float = 1e-9) -> bool:
    """Whether ``a`` is below ``b`` by more than ``rel`` relative."""
    return a < b - rel * max(abs(b), 1e-300)


def table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def reduced(trials: int | None) -> str:
    return f" (reduced: {trials} trial{'s' if trials != 1 else ''} per sweep point)" if trials else ""


def plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def notes(spec: Mapping[str, Any]) -> list[str]:
    """The spec's notes, one line each (whitespace folded), without the ones that point at the docs."""
    return [" ".join(str(n).split()) for n in spec.get("notes") or [] if "docs/" not in str(n)]


def regenerate(page: str, command: str, sources: Sequence[Source]) -> str:
    """The paragraph that says how the page is made."""
    runs = []
    for s in sources:
        sets = "".join(f' --set "{o}"' for o in s.overrides)
        runs.append(f"sensorsched run {s.spec.relative_to(ROOT)}{sets} --out out/docs/{page}/{s.name}")
    return ("This page is generated: every number, table, figure and every statement of a finding is computed "
            f"by\n\n```\n{command}\n```\n\nwhich runs\n\n```\n" + "\n".join(runs) + "\n```\n\n"
            f"(a finished run in `out/docs/{page}` is only re-exported: after a change to the code add `--fresh`, "
            "which starts the runs over), reduces each run's `results.csv` and `trials.jsonl` to "
            f"`docs/scripts/data/{page}.json` and renders this page and its figures from that "
            f"file. `{command} --from-data --check --spot` (the test of this page) re-renders the page from the "
            "file and re-runs trial 0 of a few sweep points to check that the file is what the code gives "
            "now.")


# --- figures ---------------------------------------------------------------------------------------------------
def pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.rcParams.update({"font.size": 10, "axes.grid": True, "grid.alpha": 0.3, "savefig.dpi": 160,
                         "figure.dpi": 100, "legend.framealpha": 0.9})
    return plt


MARKERS = {"constant": "o", "first-order": "s", "knockdown": "D", "periodic-riccati": "^", "coordinated": "v"}
# schedulers that often coincide are drawn broad and pale under thin ones, so both stay visible
STYLES = {
    "constant": {"linewidth": 5.0, "alpha": 0.45, "markersize": 10},
    "first-order": {"linewidth": 1.6, "linestyle": "--", "markersize": 5, "markerfacecolor": "none"},
    "knockdown": {"linewidth": 5.0, "alpha": 0.45, "markersize": 10},
    "periodic-riccati": {"linewidth": 1.6, "linestyle": ":", "markersize": 6, "markerfacecolor": "none"},
    "coordinated": {"linewidth": 1.6, "linestyle": "-.", "markersize": 6},
}
COLOURS = {"constant": "C0", "first-order": "C1", "knockdown": "C2", "periodic-riccati": "C4", "coordinated": "C3"}


def marker(label: str) -> str:
    return MARKERS.get(label, "x")


def style(label: str, base: str | None = None) -> dict[str, Any]:
    """Line style of a scheduler's curve (``base``: the scheduler whose marker a variant label takes)."""
    key = base or label
    st = {"marker": marker(key), "color": COLOURS.get(label, "C5"), "label": label, "markersize": 6,
          "linewidth": 1.8}
    st.update(STYLES.get(label, {"linestyle": "--", "linewidth": 1.8}))
    return st


def save(fig: Any, path: Path) -> None:
    fig.savefig(path, dpi=160, bbox_inches="tight", metadata={"Software": None})
    import matplotlib.pyplot as plt

    plt.close(fig)

