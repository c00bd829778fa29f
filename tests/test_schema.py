"""One schema toolkit (runtime/core/schema.py) under the validators of the runtime's inputs.

Every validator's error is a ``core.schema.InputError`` carrying (source, key, reason) and saying
them in one line; the scenario and the fly configuration parse ``--set`` with the one parser and
name a misspelt key with the one did-you-mean helper; only the toolkit reads TOML text or
guesses names. Errors survive pickling (a campaign's worker raises them, its client reads them).
"""
from __future__ import annotations

import ast
import copy
import pickle
import tomllib
from pathlib import Path

import pytest
from cli_inputs import fly_config_text, toml_dumps

from tiltmrac.runtime import params as P
from tiltmrac.runtime.campaign.draws import DrawError, parse_vary
from tiltmrac.runtime.campaign.driver import CampaignError
from tiltmrac.runtime.core import logio, schema
from tiltmrac.runtime.flight import config as C
from tiltmrac.runtime.mission import scenario as S

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper_cart.toml"
ERRORS = (P.ParameterError, S.ScenarioError, C.FlyConfigError, logio.RunDirError, DrawError, CampaignError)


def fly_file(tmp_path, edit=lambda doc: None) -> Path:
    doc = tomllib.loads(fly_config_text("/nonexistent/tiltmrac-servos", out="flight"))
    edit(doc)
    path = tmp_path / "fly.toml"
    path.write_text(toml_dumps(doc))
    return path


@pytest.mark.parametrize("error", ERRORS, ids=lambda e: e.__name__)
def test_every_validator_error_is_one_input_error(error):
    assert issubclass(error, schema.InputError) and issubclass(error, ValueError)
    err = error("a.b", "must be > 0, got -1", "f.toml")
    assert (err.source, err.key, err.reason) == ("f.toml", "a.b", "must be > 0, got -1")
    assert str(err) == "f.toml: " + error.KEY_FORMAT.format(key="a.b") + "must be > 0, got -1"
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is error and (back.source, back.key, back.reason, str(back)) == \
        (err.source, err.key, err.reason, str(err))


def test_the_parts_are_said_only_when_known():
    assert str(schema.InputError(None, "not valid TOML: x", "f.toml")) == "f.toml: not valid TOML: x"
    assert str(schema.InputError("k", "missing")) == "'k': missing"
    assert str(P.ParameterError("KP", "must be symmetric", "p.toml")) == "p.toml: parameter 'KP': must be symmetric"


def test_a_fly_configuration_error_carries_file_key_and_reason(tmp_path):
    path = fly_file(tmp_path, lambda doc: doc["autopilot"].update(T_max=-1.0))
    with pytest.raises(C.FlyConfigError) as info:
        C.load_fly_config(path)
    assert (info.value.source, info.value.key) == (str(path), "autopilot.T_max")
    assert info.value.reason == "must be > 0, got -1.0"


def test_a_misspelt_fly_key_is_named_with_the_one_helper(tmp_path):
    path = fly_file(tmp_path, lambda doc: doc["mocap"].update(timeout_msec=100.0))
    with pytest.raises(C.FlyConfigError) as info:
        C.load_fly_config(path)
    assert info.value.key == "mocap.timeout_msec" and "did you mean 'timeout_ms'?" in info.value.reason


def test_fly_and_scenario_parse_set_alike(tmp_path):
    """The same misspelt --set is answered by the same words, naming the --set text as the source."""
    with pytest.raises(S.ScenarioError) as scen:
        S.load(PAPER, ["rope.lenght=1.0"])
    with pytest.raises(C.FlyConfigError) as fly:
        C.load_fly_config(fly_file(tmp_path), ["autopilot.ulr=udpin:127.0.0.1:1"])
    assert scen.value.source == "--set rope.lenght=1.0" and fly.value.source == "--set autopilot.ulr=udpin:127.0.0.1:1"
    assert scen.value.reason.startswith("unknown key; did you mean 'length'? known keys of [rope]: ")
    assert fly.value.reason.startswith("unknown key; did you mean 'url'? known keys of [autopilot]: ")
    with pytest.raises(C.FlyConfigError, match="one dot"):
        C.load_fly_config(fly_file(tmp_path), ["a.b.c=1"])


def test_a_fly_set_keeps_urls_and_paths_as_text(tmp_path):
    cfg = C.load_fly_config(fly_file(tmp_path), ["autopilot.url=udpin:127.0.0.1:14600", "servos.port=/tmp/x/y"])
    assert cfg["autopilot"]["url"] == "udpin:127.0.0.1:14600" and cfg["servos"]["port"] == "/tmp/x/y"


def test_the_fly_schema_types_come_from_its_rules():
    assert C.SCHEMA == {s: {k: r.type for k, r in keys.items()} for s, keys in C.RULES.items()}
    assert C.SCHEMA["autopilot"]["system_id"] is int and C.SCHEMA["servos"]["ids"] is list


def test_run_directory_draw_and_campaign_errors_name_their_source(tmp_path):
    (tmp_path / "x").write_text("")
    with pytest.raises(logio.RunDirError) as run:
        logio.check_out_dir(tmp_path / "x")
    assert run.value.source == f"--out {tmp_path / 'x'}" and run.value.reason == "exists and is not a directory"
    with pytest.raises(DrawError) as vary:
        parse_vary("cart.mass")
    assert vary.value.source == "--vary 'cart.mass'" and vary.value.reason.startswith("expected KEY=DIST")


def test_parameter_files_that_are_not_text_are_answered_in_one_line(tmp_path):
    bad = tmp_path / "p.toml"
    bad.write_bytes(b"\xff\xfe KP = 1")
    with pytest.raises(P.ParameterError) as info:
        P.load(bad)
    assert info.value.source == str(bad) and "not UTF-8" in info.value.reason


def test_only_the_toolkit_reads_toml_or_guesses_names():
    """tomllib and difflib are imported by core/schema.py alone; every other module asks it."""
    offenders = []
    for path in sorted((ROOT / "runtime").rglob("*.py")):
        if path == ROOT / "runtime" / "core" / "schema.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            offenders += [f"{path.relative_to(ROOT)}:{node.lineno} {n}" for n in names if n in ("tomllib", "difflib")]
    assert offenders == []


def test_one_rule_type_reads_scenarios_and_fly_configurations():
    rules = [r for keys in S.SCHEMA.values() for r in keys.values()] + \
        [r for keys in C.RULES.values() for r in keys.values()]
    assert all(type(r) is schema.Rule for r in rules)


def test_read_value_reads_by_the_rule():
    R = schema.Rule
    err = schema.InputError
    assert schema.read_value("k", 3, R("float", lo=0.0), None, err) == 3.0
    assert schema.read_value("k", [1, 2], R("vec", n=2), None, err).tolist() == [1.0, 2.0]
    for value, rule, words in ((True, R("float"), "must be a number"), (float("nan"), R("float"), "finite"),
                               (0.0, R("float", lo=0.0), "must be > 0"), (2, R("int", hi=1), "must be <= 1"),
                               ("x", R("str", choices=("a", "b")), "one of a, b"), (1, R("bool"), "true or false"),
                               ("x", R("list"), "an array"), ([1, True], R("vec", n=2), "array of numbers")):
        with pytest.raises(err, match=words):
            schema.read_value("k", copy.deepcopy(value), rule, "f.toml", err)


def test_the_example_of_docs_runtime_md_prints_what_it_says(capsys, monkeypatch):
    """Each Python block of docs/runtime.md runs from the repository root; its "# " lines are its output."""
    import re

    monkeypatch.chdir(ROOT)
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "runtime.md").read_text(), re.S)
    assert blocks
    for block in blocks:
        exec(compile(block, "docs/runtime.md", "exec"), {})
        said = [line[2:] for line in block.splitlines() if line.startswith("# ")]
        assert capsys.readouterr().out.splitlines() == said
