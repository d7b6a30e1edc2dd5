"""End to end: a real uvicorn on loopback, the SDK against it, the docs page in Chromium."""

from __future__ import annotations

import asyncio
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest
from hexapose_client import (
    AsyncClient,
    AuthenticationError,
    Client,
    NotFoundError,
    ServiceUnavailableError,
    UnprocessableEntityError,
    models,
)
from live import descendants, live_server

GOAL = models.Pose(euler=[0.05, 0.07, -0.1])


@pytest.fixture(scope="module")
def url():
    with live_server() as u:
        yield u


def test_sdk_sync_against_live_server(url) -> None:
    with Client(url) as c:
        assert c.health().status == "ok"
        res = c.plan(models.PlanRequest(goal=GOAL, output="both"))
        assert res.status == "ok" and res.report is not None and res.report.feasible
        assert res.trajectory is not None and res.ros is not None
        assert len(res.trajectory.times) == len(res.ros.points)
        assert [r.name for r in c.robots()] == ["phantomx", "pxmark4"]
        assert "quintic" in [b.name for b in c.backends()]
        desc = c.robot("pxmark4")
        assert desc["name"] == "pxmark4"
        cmp = c.compare(models.CompareRequest(goal=GOAL, backends=["quintic", "linear"]))
        assert [row.backend for row in cmp.rows] == ["quintic", "linear"]
        axis = models.Axis(min=-0.3, max=0.3, num=21)
        ws = c.workspace(models.WorkspaceRequest(grid=models.GridSpec(pitch=axis, roll=axis)))
        assert ws.status == "ok" and 0 < ws.feasible_fraction < 1
        rg = c.ranges(models.RangesRequest(pose=models.Pose(euler=[0.0, 0.05, 0.0])))
        assert rg.status == "ok" and rg.ranges is not None
        pitch = rg.ranges["pitch"]
        assert pitch.min < 0.05 < pitch.max and pitch.unit == "rad"
        assert pitch.max_binding is not None and pitch.max_binding.check == "joint_position"
        assert c.ranges({"pose": {"euler": [0, 0.6, 0]}}).status == "infeasible"
        urdf = (
            Path(__file__).parent / "data" / "phantomx_description" / "phantomx.urdf"
        ).read_text()
        imported = c.import_robot(models.RobotImportRequest(urdf=urdf, foot=[0.0, 0.133, 0.0]))
        assert imported.legs["RF"].joints == ["j_c1_rf", "j_thigh_rf", "j_tibia_rf"]
        goal = GOAL.model_dump(exclude_none=True)
        ros = c.plan({"robot": imported.robot, "goal": goal, "output": "ros"}).ros
        assert ros is not None and ros.joint_names[:3] == ["j_c1_rf", "j_thigh_rf", "j_tibia_rf"]
        with pytest.raises(UnprocessableEntityError) as e:
            c.import_robot({"urdf": urdf})
        assert e.value.field == "foot"
        with pytest.raises(UnprocessableEntityError) as e:
            c.plan({"goal": {"euler": [0, 0, 0]}, "robot": "hexbot"})
        assert e.value.status_code == 422 and e.value.body["detail"][0]["loc"] == ["body", "robot"]
        assert e.value.field == "robot" and e.value.value == "hexbot" and e.value.errors
        assert e.value.request_id
        with pytest.raises(NotFoundError):
            c.robot("hexbot")


def test_sdk_async_against_live_server(url) -> None:
    async def go():
        async with AsyncClient(url) as c:
            results = await asyncio.gather(
                *(c.plan(models.PlanRequest(goal=GOAL)) for _ in range(4))
            )
            ik = await c.ik(models.IKRequest(pose=GOAL))
            return results, ik

    results, ik = asyncio.run(go())
    assert all(r.status == "ok" for r in results)
    assert all(leg.reachable for leg in ik.legs.values())


def test_sdk_retries_a_real_503_honouring_retry_after() -> None:
    env = {
        "HEXAPOSE_MAX_CONCURRENCY": "1",
        "HEXAPOSE_MAX_QUEUE": "0",
        "HEXAPOSE_RETRY_AFTER_S": "1",
    }
    options = models.PlanOptions(t_search="iterative", iterative_step=0.0005)
    slow = models.PlanRequest(goal=GOAL, options=options)
    with live_server(env) as u:
        slow_s: list[float] = []

        def hold_the_worker() -> None:
            t0 = time.perf_counter()
            Client(u, timeout=60).plan(slow)
            slow_s.append(time.perf_counter() - t0)

        busy = threading.Thread(target=hold_the_worker)
        busy.start()
        time.sleep(0.1)
        with Client(u, max_retries=0) as c:
            with pytest.raises(ServiceUnavailableError) as e:
                c.plan(models.PlanRequest(goal=GOAL))
            # estimated from the queue (the job ahead at the lane's recent job time), at least
            # the configured 1 s
            assert int(e.value.response.headers["retry-after"]) >= 1
        with Client(u, max_retries=5) as c:
            assert c.plan(models.PlanRequest(goal=GOAL)).status == "ok"
        busy.join()
        # the slow request outlasted a retry wait: the refusal and the retries were real
        assert slow_s and slow_s[0] > 0.3, slow_s


def test_no_worker_process_outlives_the_server() -> None:
    before = {int(p.name) for p in Path("/proc").glob("[0-9]*")}
    with live_server() as u:
        with Client(u) as c:
            assert c.plan(models.PlanRequest(goal=GOAL)).status == "ok"
        workers = descendants(os.getpid()) - before
        assert len(workers) >= 3  # uvicorn, the forkserver, its workers
    deadline = time.monotonic() + 10
    while (
        alive := {p for p in workers if Path(f"/proc/{p}").exists()}
    ) and time.monotonic() < deadline:
        time.sleep(0.1)
    zombies = {
        p for p in alive if "Z" in Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[0]
    }
    assert alive <= zombies, f"left running: {sorted(alive - zombies)}"


def test_api_key_with_sdk() -> None:
    with live_server({"HEXAPOSE_API_KEY": "lab-key"}) as u:
        with Client(u) as c, pytest.raises(AuthenticationError):
            c.plan(models.PlanRequest(goal=GOAL))
        with Client(u, api_key="lab-key") as c:
            assert c.plan(models.PlanRequest(goal=GOAL)).status == "ok"


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")
# no sandbox (root in CI), no GPU, and nothing that reaches the network on its own
QUIET_CHROMIUM = (
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)


@pytest.mark.skipif(CHROMIUM is None and not os.environ.get("CI"), reason="no chromium here")
def test_docs_page_renders_in_headless_chromium(url) -> None:
    assert CHROMIUM is not None, "CI installs Debian's chromium; it is missing"
    with tempfile.TemporaryDirectory() as profile:
        out = subprocess.run(
            [
                CHROMIUM,
                "--headless",
                *QUIET_CHROMIUM,
                f"--user-data-dir={profile}",
                "--virtual-time-budget=15000",
                "--dump-dom",
                f"{url}/docs",
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
    dom = out.stdout
    assert "swagger-ui" in dom, out.stderr[-2000:]
    for op in ("/v1/plan", "/v1/plan/compare", "/v1/workspace", "/v1/kinematics/ik", "/healthz"):
        assert op in dom, f"{op} not rendered"
    assert "opblock" in dom  # Swagger UI rendered the operations, not just the shell


@pytest.mark.skipif(CHROMEDRIVER is None and not os.environ.get("CI"), reason="no chromedriver")
def test_docs_try_it_out_executes_every_example_of_every_post_with_200(url) -> None:
    """Click "Try it out" on every POST operation of /docs in headless Chromium (Debian's
    chromium and chromedriver, driven by selenium), then choose each of its examples in turn
    and "Execute": every example must answer 200."""
    assert CHROMIUM is not None and CHROMEDRIVER is not None, "CI installs chromium-driver"
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support import expected_conditions as ec
    from selenium.webdriver.support.ui import WebDriverWait

    from app.main import create_app

    spec = create_app().openapi()
    expected = {
        (path, name)
        for path, item in spec["paths"].items()
        if "post" in item
        for name in item["post"]["requestBody"]["content"]["application/json"].get(
            "examples", {"(schema)": None}
        )
    }
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in ("--headless=new", *QUIET_CHROMIUM, "--window-size=1400,1000"):
        opts.add_argument(flag)
    statuses: dict[tuple[str, str], str] = {}
    bodies: dict[tuple[str, str], str] = {}
    with tempfile.TemporaryDirectory() as profile:
        opts.add_argument(f"--user-data-dir={profile}")
        driver = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=opts)
        try:
            driver.set_page_load_timeout(60)
            driver.get(f"{url}/docs")
            wait = WebDriverWait(driver, 30, poll_frequency=0.05)
            wait.until(ec.presence_of_element_located((By.CSS_SELECTOR, ".opblock-post")))
            n_ops = len(driver.find_elements(By.CSS_SELECTOR, ".opblock-post"))
            for i in range(n_ops):
                op = driver.find_elements(By.CSS_SELECTOR, ".opblock-post")[i]
                path = op.find_element(By.CSS_SELECTOR, ".opblock-summary-path").text
                driver.execute_script("arguments[0].scrollIntoView(true);", op)
                op.find_element(By.CSS_SELECTOR, ".opblock-summary").click()
                btn = WebDriverWait(op, 10, poll_frequency=0.05).until(
                    lambda o: o.find_element(By.CSS_SELECTOR, "button.try-out__btn")
                )
                driver.execute_script("arguments[0].click();", btn)
                statuses.update(_execute_each_example(driver, op, path, bodies))
                summary = op.find_element(By.CSS_SELECTOR, ".opblock-summary")
                driver.execute_script("arguments[0].click();", summary)  # closed: a lighter page
            driver.save_screenshot(str(Path(profile) / "docs.png"))
        finally:
            driver.quit()
    assert set(statuses) == expected, set(statuses) ^ expected
    assert all(v == "200" for v in statuses.values()), statuses
    # each example was really chosen: the two ranges examples answer differently
    assert '"infeasible"' in bodies[("/v1/workspace/ranges", "infeasible")]
    assert '"infeasible"' not in bodies[("/v1/workspace/ranges", "standing")]


def _execute_each_example(driver, op, path, bodies) -> dict:
    """Choose each example of the operation ``op`` (in Try-it-out mode) and Execute it; the
    status of each response by (path, example name), its text into ``bodies``."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select, WebDriverWait

    out = {}
    choices = op.find_elements(
        By.CSS_SELECTOR, ".opblock-section-request-body .examples-select select"
    )
    names = (
        [o.get_attribute("value") for o in Select(choices[0]).options] if choices else ["(schema)"]
    )
    for name in names:
        if choices:
            select = op.find_element(
                By.CSS_SELECTOR, ".opblock-section-request-body .examples-select select"
            )
            Select(select).select_by_value(name)
        clear = op.find_elements(By.CSS_SELECTOR, "button.btn-clear")
        if clear:  # the previous example's response: gone before this one is executed
            driver.execute_script("arguments[0].click();", clear[0])
            WebDriverWait(op, 10, poll_frequency=0.05).until(
                lambda o: not o.find_elements(By.CSS_SELECTOR, ".live-responses-table")
            )
        exe = WebDriverWait(op, 10, poll_frequency=0.05).until(
            lambda o: o.find_element(By.CSS_SELECTOR, "button.execute")
        )
        driver.execute_script("arguments[0].click();", exe)
        cell = WebDriverWait(op, 60, poll_frequency=0.05).until(
            lambda o: o.find_element(
                By.CSS_SELECTOR, ".live-responses-table tbody .response-col_status"
            )
        )
        out[(path, name)] = cell.text.strip().split()[0]
        body = op.find_element(
            By.CSS_SELECTOR, ".live-responses-table tbody .response-col_description"
        )
        bodies[(path, name)] = body.get_attribute("textContent") or ""
    return out


def test_sdk_imports_without_numpy_fastapi_or_planners() -> None:
    code = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        blocked = {'numpy', 'scipy', 'fastapi', 'planners', 'app', 'starlette'}\n"
        "        if name.split('.')[0] in blocked:\n"
        "            raise ImportError('blocked: ' + name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "import hexapose_client\n"
        "from hexapose_client import Client, models\n"
        "models.PlanRequest(goal=models.Pose(euler=[0, 0.1, 0]))\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def test_the_models_and_errors_load_without_httpx_the_clients_with_it() -> None:
    """The service and its workers use the SDK's models: the clients' httpx loads on first use."""
    code = (
        "import sys\n"
        "import hexapose_client\n"
        "from hexapose_client import models, HexaposeError, RateLimitError\n"
        "before = 'httpx' in sys.modules\n"
        "from hexapose_client import AsyncClient, Client\n"
        "print(before, 'httpx' in sys.modules, Client.__name__, AsyncClient.__name__)\n"
        "hexapose_client.Nope\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.split() == ["False", "True", "Client", "AsyncClient"], out.stderr
    assert "has no attribute 'Nope'" in out.stderr


def test_cli_through_a_live_service(url, tmp_path) -> None:
    from typer.testing import CliRunner

    from app.cli import cli

    runner = CliRunner()
    r = runner.invoke(
        cli,
        [
            "plan",
            "--yaw",
            "3",
            "--url",
            url,
            "--plot",
            str(tmp_path / "p.png"),
            "--csv",
            str(tmp_path / "q.csv"),
        ],
        catch_exceptions=False,
    )
    assert r.exit_code == 0, r.output
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG" and (tmp_path / "q.csv").exists()
    r = runner.invoke(cli, ["plan", "--pitch", "40"], env={"HEXAPOSE_URL": url})
    assert r.exit_code == 1 and "infeasible" in r.output
    r = runner.invoke(cli, ["fk", "--leg", "RF", "--q", "45,0,-90", "--url", url])
    assert r.exit_code == 0 and "0.08273" in r.output
    here = runner.invoke(cli, ["ranges", "--euler", "3,0,0"])
    there = runner.invoke(cli, ["ranges", "--euler", "3,0,0", "--url", url])
    assert there.exit_code == 0 and there.output == here.output and "RF.coxa" in there.output
    r = runner.invoke(cli, ["compare", "--yaw", "3", "--url", url])
    assert r.exit_code == 0 and "quintic" in r.output
    r = runner.invoke(cli, ["plan", "--backend", "nope", "--url", url])  # the service's 422
    assert r.exit_code == 2 and "backend" in r.stderr and "nope" in r.stderr
