"""Hostile input of the third wave (issue 27): numbers the layer did not see, plugin selections that name
nothing. Each case here also has a row in docs/reliability.md (tests/test_reliability_doc.py)."""

from __future__ import annotations

import io
from contextlib import redirect_stderr, redirect_stdout

import pytest

from sensorsched._internal import registry
from sensorsched._internal.cli import main
from sensorsched._internal.loader import load_yaml
from sensorsched._internal.numbers import number_problem
from sensorsched.errors import PluginError


def test_an_exponent_without_a_decimal_point_is_a_number_as_in_yaml_1_2():
    doc = load_yaml("a: 1e300\nb: 2E-3\nc: -4e+2\nd: '1e3'\ne: 1_000e1\nf: 12\ng: 1.5e3\n", "x.yaml")
    assert doc == {"a": 1e300, "b": 2e-3, "c": -400.0, "d": "1e3", "e": 1e4, "f": 12, "g": 1500.0}
    assert isinstance(doc["f"], int)


@pytest.mark.parametrize("text, message", [("1e300", "1e+300 is out of range"), ("nan", "must be a number, got nan"),
                                           ("-inf", "must be finite, got -inf")])
def test_text_that_reads_as_a_number_is_checked_as_that_number(text, message):
    sub, msg = number_problem(text, float | None, path=".a_max")
    assert sub == ".a_max" and msg.startswith(message) and f"(given as the text {text!r})" in msg


def test_text_is_left_to_its_field_where_text_is_allowed_or_no_number_is_meant():
    assert number_problem("1e300", str | float) is None  # the field takes text
    assert number_problem("auto", float | None) is None  # not a number: pydantic names what it expects
    assert number_problem("12.5", float) is None  # a number within range, given as text


def _validate(*args: str) -> tuple[int, str]:
    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()):
        code = main(["validate", *args])
    return code, err.getvalue()


def test_a_limit_of_1e300_is_refused_however_it_is_written(tmp_path):
    spec = tmp_path / "s.yaml"
    base = ("scenario: {path: {type: circle}, footprint: {type: disk, radius: 5.0}, points: {count: 2},\n"
            "  vehicle: {a_max: %s}}\nschedulers: [{type: constant}]\n")
    for written in ("1e300", "'1e300'", "1.0e+300"):
        spec.write_text(base % written)
        code, err = _validate(str(spec))
        assert code == 2 and "scenario.vehicle.a_max: 1e+300 is out of range" in err, (written, err)
    spec.write_text(base % "2e0")
    assert _validate(str(spec))[0] == 0
    code, err = _validate(str(spec), "--set", "vehicle.v_max=1e300")
    assert code == 2 and "scenario.vehicle.v_max: 1e+300 is out of range" in err


@pytest.mark.parametrize("var, value", [("SENSORSCHED_PLUGINS", "builtin,circle"),
                                        ("SENSORSCHED_DISABLE_PLUGINS", "knockdwn")])
def test_a_plugin_selection_naming_no_entry_point_says_so(monkeypatch, var, value):
    monkeypatch.setenv(var, value)
    bad = value.split(",")[-1]
    with pytest.raises(PluginError, match=rf"{var} names '{bad}', which no installed package declares as a "
                                          r"sensorsched entry point \(installed: .*knockdown"):
        registry.Registry().load_entry_points()


def test_a_plugin_selection_of_real_names_loads_them(monkeypatch):
    monkeypatch.setenv("SENSORSCHED_PLUGINS", "paths,footprints")
    monkeypatch.delenv("SENSORSCHED_DISABLE_PLUGINS", raising=False)
    reg = registry.Registry()
    reg.load_entry_points()
    assert "circle" in reg.names("path") and reg.names("scheduler") == []
