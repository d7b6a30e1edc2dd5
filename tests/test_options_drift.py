"""Each back-end declares its options once (planners/options.py); the API's schema, the SDK's
static models, the CLI's flags and the docs' table are derived from that declaration, and these
tests fail the moment any of them drifts."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
from hexapose_client import models as m
from typer.testing import CliRunner

from app.api_models import build_models
from app.cli import build_cli
from planners.planning import PlanOptions, backend_names, get_backend, option_specs

ROOT = Path(__file__).resolve().parents[1]


def test_the_sdk_options_are_the_declared_ones_field_by_field() -> None:
    derived = build_models().PlanOptions.model_json_schema()["properties"]
    static = m.PlanOptions.model_json_schema()["properties"]
    assert list(static) == list(derived)  # same fields, same order
    for name in derived:
        assert static[name] == derived[name], name


def test_the_shared_options_agree_between_core_and_sdk() -> None:
    core = {f.name for f in dataclasses.fields(PlanOptions)} - {"backend", "max_samples"}
    core -= {"sample_output"}  # set by the service from `output`
    assert core == set(m.PlanOptionsBase.model_fields)


def test_every_declared_option_has_bounds_or_choices_and_one_owner_spec() -> None:
    specs = option_specs()
    for name in backend_names():
        for spec in get_backend(name).options.specs():
            assert specs[spec.name][0] == spec  # one spec per name, whoever declares it
            assert spec.help.startswith(f"{name}:") or len(specs[spec.name][1]) > 1, spec
            if spec.kind in ("int", "float"):
                assert spec.ge is not None and spec.le is not None, spec.name
            if spec.kind == "choice":
                assert spec.default in spec.choices, spec.name


@pytest.mark.parametrize("command", ["plan", "compare"])
def test_the_cli_has_a_flag_per_option(command: str) -> None:
    out = CliRunner().invoke(build_cli(), [command, "--help"], terminal_width=200)
    assert out.exit_code == 0
    for name, (spec, _) in option_specs().items():
        flag = "--" + name.replace("_", "-").lower()
        assert flag in out.output, flag
        if spec.kind == "bool":
            assert f"--no-{flag[2:]}" in out.output


def test_the_options_table_in_the_docs_is_the_declarations() -> None:
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "options_table.py"), "--check"],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr


def test_an_undeclared_option_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match=r"options\.nodez: no registered back-end has this"):
        PlanOptions.create(nodez=40)
    with pytest.raises(ValueError, match=r"options\.nodes: must be <= 200, got 201"):
        PlanOptions.create(nodes=201)
    with pytest.raises(ValueError, match=r"options\.objective: must be one of"):
        PlanOptions.create(objective="fastest")
