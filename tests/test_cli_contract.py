"""The CLI's contract, for every option of every command (enumerated from the command tree, so a
new option is covered without new test code): a bad value is one line on stderr,
``error: --option: why (got value)``, and exit code 2; an unreachable service is exit 3;
boolean options are flags; a closed pipe is not a failure."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from app.cli import build_cli

ROOT = Path(__file__).resolve().parents[1]
GROUP = typer.main.get_command(build_cli())
# what each command needs to get as far as the option under test
BASE = {
    "plan": [],
    "compare": ["--backends", "quintic"],
    "fk": ["--leg", "RF", "--q", "0,40,-120"],
    "ik": ["--leg", "RF", "--foot", "0.15,0,-0.09"],
    "workspace": ["--n", "5"],
    "robots export": ["phantomx"],
    "robots import": [
        str(ROOT / "tests" / "data" / "phantomx_description" / "phantomx.urdf"),
        "--foot",
        "0,0.133,0",
    ],
    "serve": [],
    "sweep": [str(ROOT / "docs" / "examples" / "sweep.yaml"), "--workers", "0"],
}
# bad values for string options, by flag (the rest by type: numbers get "abc")
BAD = {
    "--robot": "nope",
    "--backend": "nope",
    "--backends": "quintic,nope",
    "--then-backend": "nope",
    "--support": "RF,XX",
    "--path": "sideways",
    "--leg": "XX",
    "--q": "1,2",
    "--foot": "a,b,c",
    "--goal": "1",
    "--objective": "fastest",
    "--solver": "nope",
    "--t-search": "nope",
    "--url": "http://127.0.0.1:9",
    "--plot": "/nonexistent-dir/p.png",
    "--csv": "/nonexistent-dir/p.csv",
    "--npz": "/nonexistent-dir/p.npz",
    "--out": "/nonexistent-dir/w.png",
    "--scheduler": "not-an-address",
    "--yaml": "/nonexistent-dir/px.yaml",
    "--name": "not a name!",
    "--body-link": "nope",
    "--euler": "1",
    "--position": "1,2",
    "--host": None,  # any host string is taken; a bad one fails when binding
    "--log-level": None,  # uvicorn's own
}
NEEDS = {"--then-backend": ["--retarget-at", "0.2"]}


def _commands():
    for name, cmd in GROUP.commands.items():
        if hasattr(cmd, "commands"):  # a sub-group (robots)
            yield name, cmd
            for sub, c in cmd.commands.items():
                yield f"{name} {sub}", c
        else:
            yield name, cmd


CASES = []
for cname, cmd in _commands():
    for p in cmd.params:
        if getattr(p, "param_type_name", "") != "option" or not p.opts[0].startswith("--"):
            continue
        flag = p.opts[0]
        if flag in ("--help", "--install-completion", "--show-completion"):
            continue
        CASES.append(pytest.param(cname, p, id=f"{cname} {flag}"))


def _invoke(args: list[str]):
    return CliRunner().invoke(build_cli(), args, catch_exceptions=False)


@pytest.mark.parametrize(("command", "param"), CASES)
def test_every_option_refuses_a_bad_value_in_one_line(command: str, param, tmp_path) -> None:
    flag = param.opts[0]
    if param.is_flag:  # a flag takes no value
        args, expect = [flag, "true"], 2
    else:
        bad = BAD.get(flag, "abc")
        if bad is None or (command == "serve" and flag != "--port"):
            pytest.skip(f"{flag} is not validated by hexapose")
        args = [flag, bad, *NEEDS.get(flag, [])]
        expect = 3 if flag == "--url" else 2
    if command == "sweep":
        args += [] if flag == "--out" else ["--out", str(tmp_path / "r.parquet")]
        if flag == "--out":
            args = [flag, "/etc/hostname"]  # a file where the dataset's folder would go
    r = _invoke([*command.split(), *BASE.get(command, []), *args])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.exit_code == expect, (r.exit_code, r.stdout[-500:], r.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    named = flag if flag != "--then-backend" else "--backend"  # the second plan's back-end
    assert named in lines[0] or (command == "robots export" and "NAME" in lines[0]), lines[0]


def test_an_unknown_option_and_a_missing_one_are_one_line_too() -> None:
    r = _invoke(["plan", "--nope", "1"])
    assert r.exit_code == 2 and r.stderr.strip().startswith("error: --nope: no such option")
    r = _invoke(["fk", "--q", "0,0,0"])
    assert r.exit_code == 2 and r.stderr.strip() == "error: --leg: missing (it has no default)"
    r = _invoke(["plan", "--yaw", "abc"])
    assert r.stderr.strip() == (
        "error: --yaw: Input should be a valid number, unable to parse string as a number "
        "(got 'abc')"
    )


def test_boolean_options_are_shown_as_flags() -> None:
    out = CliRunner().invoke(build_cli(), ["plan", "--help"], terminal_width=200).stdout
    line = next(ln for ln in out.splitlines() if ln.strip().startswith("--json"))
    assert "<bool>" not in line and "BOOLEAN" not in line
    assert "--follow-path / --no-follow-path" in out


def test_a_closed_pipe_is_not_a_failure() -> None:
    for args, code in ((["--yaw", "3"], 0), (["--pitch", "40"], 1), (["--yaw", "3", "--json"], 0)):
        p = subprocess.run(
            f"{sys.executable} -m app.cli plan {' '.join(args)} | head -1; exit ${{PIPESTATUS[0]}}",
            shell=True,
            executable="/bin/bash",
            cwd=ROOT,
            capture_output=True,
            text=True,
        )
        assert p.returncode == code, (args, p.returncode, p.stderr)  # the plan's own status
        assert "Traceback" not in p.stderr and "BrokenPipe" not in p.stderr


def test_every_command_that_can_use_a_service_takes_url() -> None:
    for name, cmd in _commands():
        # serve and view start the service; sweep runs on a dask cluster (--scheduler)
        if name in ("serve", "view", "sweep") or (hasattr(cmd, "commands") and name != "robots"):
            continue
        flags = {o for p in cmd.params for o in getattr(p, "opts", [])}
        assert "--url" in flags, name
        url = next(p for p in cmd.params if "--url" in getattr(p, "opts", []))
        assert url.envvar == "HEXAPOSE_URL", name
