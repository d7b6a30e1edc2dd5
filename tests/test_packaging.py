"""The container recipe and the CLI (no Docker engine runs here: the Dockerfile is read)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_dockerfile_is_multistage_slim_non_root_with_healthcheck() -> None:
    text = (ROOT / "Dockerfile").read_text()
    froms = re.findall(r"^FROM\s+(\S+)", text, re.M)
    assert len(froms) >= 2 and all("slim" in f for f in froms)
    assert "COPY --from=build" in text
    user = re.findall(r"^USER\s+(\S+)", text, re.M)
    assert user and user[-1] not in ("root", "0")
    assert re.search(r"^HEALTHCHECK .*\n?.*CMD \[", text, re.M)
    cmd = re.findall(r"^CMD\s+(.+)$", text, re.M)[-1]
    assert json.loads(cmd)[:2] == ["hexapose", "serve"]  # exec form, runs the service
    # numba's cache where the non-root user can write it, filled at build time
    assert re.search(r"NUMBA_CACHE_DIR=(\S+)", text) and "w.warm_up()" in text


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "app.cli", *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )


def test_cli_plan_json_and_plot(tmp_path) -> None:
    out = _cli(
        "plan",
        "--yaw",
        "3",
        "--pitch",
        "4",
        "--roll",
        "-5",
        "--json",
        "--plot",
        str(tmp_path / "p.png"),
    )
    assert out.returncode == 0, out.stderr
    body = json.loads(out.stdout[: out.stdout.rindex("}") + 1])
    assert body["status"] == "ok" and body["trajectory"]["joint_names"][0] == "RF.coxa"
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def test_cli_reports_infeasible_with_exit_code_1() -> None:
    out = _cli("plan", "--pitch", "40")
    assert out.returncode == 1 and "infeasible" in out.stdout


def test_cli_bad_input_names_the_field() -> None:
    out = _cli("plan", "--robot", "hexbot")
    assert out.returncode == 2 and "hexbot" in out.stderr and "Traceback" not in out.stderr


def test_cli_workspace_and_robots(tmp_path) -> None:
    out = _cli("workspace", "--out", str(tmp_path / "w.png"), "--n", "31")
    assert out.returncode == 0, out.stderr and "feasible" in out.stdout
    assert (tmp_path / "w.png").read_bytes()[:4] == b"\x89PNG"
    assert "phantomx" in _cli("robots").stdout


def test_demo_prints_every_leg_within_limits() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "planners"], capture_output=True, text=True, cwd=ROOT, timeout=60
    )
    assert out.returncode == 0, out.stderr
    rows = [
        line for line in out.stdout.splitlines() if line[:2] in ("RF", "RM", "RR", "LR", "LM", "LF")
    ]
    assert len(rows) == 6 and all(r.endswith("reachable") for r in rows), out.stdout
    out = subprocess.run(
        [sys.executable, "-m", "planners", "0", "5", "10"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
    )
    assert "RR" in out.stdout and "outside joint limits" in out.stdout


def test_worker_warm_up_loads_the_heavy_back_end_libraries() -> None:
    """A fresh worker's warm-up imports what back-ends import lazily and loads the compiled
    kernels, so no request pays for them; plain ``import planners`` stays light."""
    code = (
        "import sys, planners; light = {'casadi', 'toppra', 'numba'} & set(sys.modules); "
        "from app.jobs import warm_up; assert warm_up(); "
        "from planners.workspace import compiled; from planners import joint_pass, verify_kernel; "
        "from planners.backends import quintic_kernel; "
        "print(sorted(light), 'casadi' in sys.modules, 'toppra' in sys.modules, "
        "bool(compiled.codes.signatures and joint_pass.joint_pass.signatures "
        "and joint_pass.support_torques.signatures and verify_kernel.pose_reach.signatures "
        "and verify_kernel.q_legs.signatures and quintic_kernel.peaks.signatures))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
        check=True,
    )
    assert out.stdout.split() == ["[]", "True", "True", "True"], out.stdout + out.stderr
