"""The docs are a site that builds strictly, the spec reference is current, the tutorial notebook runs,
and the spec schema describes every spec and component."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


def test_mkdocs_builds_the_site_strictly(tmp_path):
    pytest.importorskip("mkdocstrings")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
                       cwd=ROOT, capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    for name in ("from_points", "to_pandas", "load_spec", "check_scheduler", "FailureRecord"):
        assert name in api, f"the API reference lacks {name}"
    assert (tmp_path / "site" / "spec-reference" / "index.html").exists()
    assert (tmp_path / "site" / "tutorial" / "index.html").exists()


def test_the_spec_reference_is_current_and_names_every_key():
    r = subprocess.run([sys.executable, str(ROOT / "docs/scripts/spec_reference.py"), "--check"], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    text = (ROOT / "docs/spec-reference.md").read_text()
    from sensorsched._internal import spec as S

    for model, prefix in ((S.Spec, ""), (S.EvaluationSpec, "evaluation."), (S.VehicleSpec, "scenario.vehicle.")):
        for f in model.model_fields:
            assert f"`{prefix}{f}`" in text, f"{prefix}{f}"
    assert "| `vehicle.v_max`" not in text and "| `scenario.vehicle.v_max` | float | `30.0` | m/s |" in text


@pytest.mark.slow
def test_the_tutorial_notebook_runs(tmp_path):
    jupytext = pytest.importorskip("jupytext")
    nbclient = pytest.importorskip("nbclient")
    nb = jupytext.read(ROOT / "docs" / "tutorial.md")
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(ROOT)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    text = "\n".join(str(o.get("text", "")) + str(o.get("data", {}).get("text/plain", "")) for o in outputs)
    assert "vehicle.v_max" in text and "knockdown" in text and "index.html" in text


def test_the_spec_schema_accepts_every_spec_and_lists_every_component(registry):
    jsonschema = pytest.importorskip("jsonschema")
    r = subprocess.run([sys.executable, "-m", "sensorsched", "schema", "spec"], capture_output=True, text=True,
                       cwd=ROOT)
    assert r.returncode == 0, r.stderr
    schema = json.loads(r.stdout)
    validator = jsonschema.Draft202012Validator(schema)
    for f in sorted((ROOT / "specs").rglob("*.yaml")):
        raw = yaml.safe_load(f.read_text())
        errors = [e.message for e in validator.iter_errors(raw)]
        assert not errors, (f, errors[:2])
    for kind in ("path", "footprint", "process", "scheduler"):
        for name in registry.names(kind):
            assert f"{kind}-{name}" in schema["$defs"], (kind, name)
    # a misspelt parameter is caught by the editor too
    bad = yaml.safe_load((ROOT / "specs/examples/constant.yaml").read_text())
    bad["schedulers"][0]["segmnts"] = 3
    assert list(validator.iter_errors(bad))
