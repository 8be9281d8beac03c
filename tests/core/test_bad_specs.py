"""Bad input gets one clear line naming the file and the field, never a traceback."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from sensorsched._internal.cli import main

ROOT = Path(__file__).resolve().parents[2]
BASE = yaml.safe_load((ROOT / "specs/examples/constant.yaml").read_text())


def _run(tmp_path, capsys, mutate, command="run"):
    raw = yaml.safe_load(yaml.safe_dump(BASE))
    raw["trials"] = 1
    mutate(raw)
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(raw))
    args = [command, str(f)] + (["--out", str(tmp_path / "o"), "--executor", "serial", "--no-progress"]
                                if command == "run" else [])
    code = main(args)
    err = capsys.readouterr().err.strip()
    return code, err, f


def _set(path, value):
    def m(raw):
        node = raw
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    return m


CASES = [
    ("unknown scheduler", _set(["schedulers", 0, "type"], "konstant"), "schedulers[0].type", "did you mean 'constant'"),
    ("unknown footprint", _set(["scenario", "footprint", "type"], "camera"), "scenario.footprint.type", "available"),
    ("V <= 0", _set(["scenario", "sensor", "V"], 0.0), "scenario.sensor.V", "> 0"),
    ("rate <= 0", _set(["scenario", "sensor", "rate"], -1.0), "scenario.sensor.rate", "greater than 0"),
    ("v_min >= v_max", _set(["scenario", "vehicle", "v_min"], 30.0), "scenario.vehicle", "v_min"),
    ("W not PSD", _set(["scenario", "process"], {"type": "wiener", "variance": [[1, 2], [2, 1]]}),
     "scenario.process.variance", "positive semi-definite"),
    ("unknown parameter", _set(["schedulers", 0, "segmnts"], 3), "schedulers[0].segmnts", "did you mean 'segments'"),
    ("J < 1", _set(["schedulers", 0, "segments"], 0), "schedulers[0].segments", ">= 1"),
    ("wrong type", _set(["trials"], "many"), "trials", "integer"),
    ("empty sweep", _set(["sweep"], {"points.count": []}), "sweep", "no values"),
    ("point never covered", _set(["scenario", "points"], {"explicit": [{"position": 10.0}, {"xy": [0.0, 0.0]}]}),
     "scenario.points.explicit[1]", "inside the footprint"),
    ("duplicate points", _set(["scenario", "points"], {"explicit": [{"position": 10.0}, {"position": 10.0}]}),
     "scenario.points.explicit[1]", "duplicates"),
    ("window > duration", _set(["evaluation", "window"], 1000.0), "evaluation", "longer than the run"),
]


@pytest.mark.parametrize("name,mutate,field,phrase", CASES, ids=[c[0] for c in CASES])
def test_bad_spec_gives_one_line(tmp_path, capsys, name, mutate, field, phrase):
    code, err, f = _run(tmp_path, capsys, mutate)
    assert code == 2
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err
    assert field in err and phrase in err, err
    if "explicit" not in field:  # scenario-building errors name the field; spec errors also the file
        assert str(f) in err, err
    assert not (tmp_path / "o" / "results.csv").exists()


def test_yaml_syntax_error_names_line(tmp_path, capsys):
    f = tmp_path / "broken.yaml"
    f.write_text("name: x\nscenario: [unclosed\n")
    assert main(["validate", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert str(f) in err and "line" in err and len(err.splitlines()) == 1


def test_yaml_never_executes_code(tmp_path, capsys):
    f = tmp_path / "evil.yaml"
    f.write_text("name: !!python/object/apply:os.system ['echo hacked']\n")
    assert main(["validate", str(f)]) == 2
    assert "not valid YAML" in capsys.readouterr().err


def test_set_override_errors_name_the_key(tmp_path, capsys):
    assert main(["validate", str(ROOT / "specs/examples/constant.yaml"), "--set", "vehicle.v_max=-3"]) == 2
    err = capsys.readouterr().err
    assert "scenario.vehicle.v_max" in err
