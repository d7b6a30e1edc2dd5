"""The active set's node functions compiled to C (:mod:`planners.backends.optimal.codegen`):
the same numbers as CasADi's VM, function by function and plan by plan (binding friction,
torque and jerk rows, a moving start, six pose coordinates); an on-disk cache that other
processes load without compiling, compiled once when two want it at once; a broken artifact
replaced; no compiler, the VM; and a fresh server that loads its code from the cache."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
import time
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import httpx
import numpy as np
import pytest
from live import live_server, metric
from test_optimal_active import _case

from planners import get_preset
from planners.backends.optimal import CACHE, OptimalOptions, casadi, codegen
from planners.backends.optimal.structures import Setup, nlp_for
from planners.planning import PlanningProblem, plan
from planners.stance import Stance

PHX = get_preset("phantomx")
G = np.radians([3.0, 6.0, -7.0])
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def code_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One cache directory for the run, shared by the xdist workers (their lock files make a
    function they both want compiled once)."""
    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    (shared / "codegen").mkdir(exist_ok=True)
    return shared / "codegen"


@pytest.fixture
def compiling(code_dir: Path):
    """Compiling on, into this module's cache directory, with a cleared NLP cache."""
    codegen.configure("auto", code_dir, shutil.which("cc") or shutil.which("gcc"))
    CACHE.clear()
    yield code_dir
    codegen.configure("off")
    CACHE.clear()


def _built(pr: PlanningProblem):
    own = pr.options.of(OptimalOptions)
    setup = Setup.of(pr, own)
    return nlp_for(pr, setup.d, setup.dy, own)[0]


def _compiled_nlp(pr: PlanningProblem):
    """``pr``'s NLP built with its node code compiled (a first build starts the compile, a
    second, after it, loads it from the disk cache)."""
    CACHE.clear()
    _built(pr)
    assert codegen.wait(600)
    CACHE.clear()
    nlp = _built(pr)
    assert nlp.code == {"node_values": "compiled", "node_vjp": "compiled"}, codegen.stats()
    return nlp


def _params(pr: PlanningProblem, nlp) -> tuple[np.ndarray, int]:
    """The NLP's parameters for ``pr`` (its own limits, T = 0.45 s) and the path's dimension."""
    from planners.backends.optimal.layout import params

    setup = Setup.of(pr, pr.options.of(OptimalOptions))
    scale = dict.fromkeys(("velocity", "acceleration", "jerk", "torque", "torque_speed"), 1.0)
    extra = {"q_margin": 0.0, "stability": 0.0, "floor": 1.0, "friction": 1.0}
    return params(pr, nlp, setup.x0, setup.B, setup.y_goal, 0.45, scale, extra), setup.dy


def test_codegen_is_available_here() -> None:
    """This machine has the C compiler the service compiles with (so no test below skips)."""
    assert shutil.which("cc") or shutil.which("gcc")


@pytest.mark.parametrize("objective", ["min_jerk", "min_energy"])
def test_compiled_node_functions_are_the_vms(compiling, objective) -> None:
    """Every output of both functions, at random node states and seeds about the standing pose,
    equals the VM's to rounding."""
    pr = PlanningProblem.create(PHX, G, objective=objective)
    nlp = _compiled_nlp(pr)
    vm = nlp.node_sx["node_values"]
    rng = np.random.default_rng(7)
    n_v, n_p = vm.size1_in(0), vm.size1_in(1)
    p, dy = _params(pr, nlp)
    assert p.size == n_p
    V = rng.uniform(-1.0, 1.0, (n_v, nlp.N + 1))
    V[:dy] *= 0.05  # poses within 3° of the start's
    ca = casadi()
    want = [np.asarray(o) for o in vm.map(nlp.N + 1).call([V, p])]
    got = [np.asarray(o) for o in nlp.node_values.call([V, p])]
    assert len(got) == len(want) >= 1
    for g, w in zip(got, want, strict=True):
        assert np.all(np.isfinite(w))
        np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-12 * np.abs(w).max())
    # the VM's row gradient, built again from the node function, against the compiled one
    v, pv = ca.SX.sym("v", n_v), ca.SX.sym("p", n_p)
    rows = vm.call([v, pv])[0]
    mu = ca.SX.sym("mu", rows.numel())
    ref = ca.Function("ref", [v, pv, mu], [ca.densify(ca.jtimes(rows, v, mu, True))])
    for k in range(5):
        seed = rng.normal(size=rows.numel())
        np.testing.assert_allclose(
            np.asarray(nlp.node_vjp(V[:, k], p, seed)),
            np.asarray(ref(V[:, k], p, seed)),
            rtol=1e-12,
            atol=1e-12 * np.abs(np.asarray(ref(V[:, k], p, seed))).max(),
        )


@pytest.mark.parametrize("case", ["default", "torque", "jerk", "moving"])
def test_a_plan_on_compiled_code_is_the_vms(compiling, case) -> None:
    """The same plan, to 1e-9 rad, in the same iterations, with the case's row binding (the
    friction cone, a torque; a jerk, minimising jerk; a moving start)."""
    pr, binds = _case(case)
    if case == "jerk":  # min_jerk's node code with jerk rows: a lighter compile than min_energy's
        pr = replace(pr, options=pr.options.replace(objective="min_jerk"))
    codegen.configure("off")
    CACHE.clear()
    vm = plan(pr, "optimal")
    assert vm.ok, vm.message
    assert {r["node_code"]["node_values"] for r in vm.details["round_log"]} == {"vm"}
    codegen.configure("auto")
    _compiled_nlp(pr)
    fast = plan(pr, "optimal")
    assert fast.ok, fast.message
    assert {r["node_code"]["node_values"] for r in fast.details["round_log"]} == {"compiled"}
    if binds is not None:
        assert fast.report[binds].worst.ratio >= 0.99, fast.report[binds].worst
    assert [r["iterations"] for r in fast.details["round_log"]] == [
        r["iterations"] for r in vm.details["round_log"]
    ]
    t = np.linspace(0.0, vm.duration, 301)
    assert fast.duration == pytest.approx(vm.duration, rel=1e-12)
    np.testing.assert_allclose(fast.motion(t).q, vm.motion(t).q, rtol=0, atol=1e-9)


_TINY = textwrap.dedent(
    """
    import json, sys, time
    import casadi as ca
    from planners.backends.optimal import codegen
    codegen.configure("auto", sys.argv[1])
    x = ca.SX.sym("x", 40)
    y = x
    for k in range(60):  # a function large enough to take its compiler a moment
        y = ca.sin(y) * ca.cos(y[::-1]) + k
    fn = ca.Function("tiny_node", [x], [y])
    box = {}
    nlp = type("N", (), {})()
    nlp.code, nlp.extra = {}, {}
    codegen.prepare(nlp, {"f": (fn, lambda ext: box.setdefault("f", ext))})
    codegen.wait(120)
    codegen.adopt(nlp)
    out = float(box["f"](ca.DM.ones(40))[0]) if "f" in box else None
    print(json.dumps({**codegen.stats(), "value": out, "want": float(fn(ca.DM.ones(40))[0])}))
    """
)


def _tiny(directory: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-c", _TINY, str(directory)],
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT), "HOME": str(directory)},
    )


def test_the_disk_cache_is_shared_by_processes_that_compile_once(tmp_path: Path) -> None:
    """Two processes wanting the same function at once: one compiles it, the other waits for
    its artifact; a third loads it; each gets the function's own numbers."""
    import json

    procs = [_tiny(tmp_path) for _ in range(2)]
    outs = [json.loads(p.communicate(timeout=240)[0]) for p in procs]
    third = json.loads(_tiny(tmp_path).communicate(timeout=240)[0])
    assert sorted(o["compiled"] for o in outs) == [0, 1], outs
    assert third["compiled"] == 0 and third["loaded"] == 1, third
    for o in [*outs, third]:
        assert o["failed"] == 0 and o["value"] == pytest.approx(o["want"], rel=1e-14), o
    assert len(list(tmp_path.glob("tiny_node_*.so"))) == 1
    assert not list(tmp_path.glob("*.lock")) and not list(tmp_path.glob(".src-*"))


def test_a_broken_artifact_is_compiled_again_and_no_compiler_leaves_the_vm(
    tmp_path: Path,
) -> None:
    ca = casadi()
    x = ca.SX.sym("x", 3)
    fn = ca.Function("small_node", [x], [ca.sin(x) * x[0]])
    box: dict = {}

    def nlp() -> SimpleNamespace:
        return SimpleNamespace(code={}, extra={})

    try:
        codegen.configure("auto", tmp_path, "/nonexistent/cc")
        n = nlp()
        codegen.prepare(n, {"f": (fn, lambda ext: box.setdefault("f", ext))})  # type: ignore[arg-type]
        assert n.code == {"f": "vm"} and not box
        assert "unusable" in codegen.stats()["reason"]
        codegen.configure(compiler=shutil.which("cc") or shutil.which("gcc"))
        stem = codegen.key(fn)
        (tmp_path / f"{stem}.so").write_bytes(b"not a shared object")
        n = nlp()
        codegen.prepare(n, {"f": (fn, lambda ext: box.setdefault("f", ext))})  # type: ignore[arg-type]
        assert n.code == {"f": "vm"}  # the broken file removed, a compile begun
        assert codegen.wait(120)
        codegen.adopt(n)  # type: ignore[arg-type]
        assert n.code == {"f": "compiled"}
        np.testing.assert_allclose(np.asarray(box["f"]([1, 2, 3])), np.asarray(fn([1, 2, 3])))
    finally:
        codegen.configure("off")


def test_a_fresh_server_runs_the_active_set_on_code_from_the_disk_cache(
    compiling, tmp_path: Path
) -> None:
    """The default structures' code compiled by one process is loaded by a new server's warm-up:
    its first min_jerk and min_energy requests run compiled, and /metrics counts the loads."""
    for objective in ("min_jerk", "min_energy"):
        nlp = _compiled_nlp(PlanningProblem.create(PHX, [0.05, 0.1, -0.12], objective=objective))
        for fn in nlp.node_sx.values():
            name = codegen.key(fn) + ".so"
            shutil.copy(compiling / name, tmp_path / name)
    # the server's compiler is the same (the same --version, so the same keys) but compiles
    # nothing: its warm-up's other structures would cost the suite minutes of CPU
    cc = tmp_path / "cc"
    real = shutil.which("cc") or shutil.which("gcc")
    cc.write_text(f'#!/bin/sh\n[ "$1" = --version ] && exec {real} --version\nexit 1\n')
    cc.chmod(0o755)
    env = {"HEXAPOSE_CODEGEN": "auto", "HEXAPOSE_CODEGEN_DIR": str(tmp_path), "CC": str(cc)}
    with live_server(env) as url:
        for objective in ("min_jerk", "min_energy"):
            body = {"goal": {"euler": [0.05, 0.1, -0.12]}, "backend": "optimal"}
            body["options"] = {"objective": objective}
            r = httpx.post(url + "/v1/plan", json=body, timeout=30)
            assert r.status_code == 200, r.text
            out = r.json()
            assert out["status"] == "ok", out.get("message")
            codes = {c for r_ in out["details"]["round_log"] for c in r_["node_code"].values()}
            assert codes == {"compiled"}, out["details"]["round_log"]
        deadline = time.monotonic() + 30
        while metric(httpx.get(url + "/metrics").text, "hexapose_codegen_loaded") < 4:
            assert time.monotonic() < deadline, httpx.get(url + "/metrics").text
            time.sleep(0.2)


def test_the_cache_directory_stays_within_its_bound_least_recently_used_first(
    tmp_path: Path,
) -> None:
    """Beyond the bound the artifacts used longest ago go first, never the one just compiled;
    loading one marks it used."""
    sizes = {"a": 3000, "b": 2000, "c": 1000, "new": 500}
    for age, (name, size) in enumerate(sizes.items()):
        path = tmp_path / f"{name}.so"
        path.write_bytes(b"x" * size)
        os.utime(path, (1000.0 + age, 1000.0 + age))  # a the oldest, new the newest
    try:
        codegen.configure(max_bytes=sum(sizes.values()) - sizes["a"])  # a must go, only a
        before = codegen.stats()["pruned"]
        codegen._prune(tmp_path / "new.so")
        assert sorted(p.stem for p in tmp_path.glob("*.so")) == ["b", "c", "new"]
        codegen.configure(max_bytes=1)  # nothing fits: all but the one just compiled go
        codegen._prune(tmp_path / "new.so")
        assert [p.stem for p in tmp_path.glob("*.so")] == ["new"]
        assert codegen.stats()["pruned"] == before + 3
    finally:
        codegen.configure(max_bytes=codegen.MAX_DISK_BYTES)
    ca = casadi()
    x = ca.SX.sym("x", 2)
    fn = ca.Function("used_node", [x], [x * x])
    try:
        codegen.configure("auto", tmp_path, shutil.which("cc") or shutil.which("gcc"))
        n = SimpleNamespace(code={}, extra={})
        codegen.prepare(n, {"f": (fn, lambda ext: None)})  # type: ignore[arg-type]
        assert codegen.wait(120)
        artifact = tmp_path / f"{codegen.key(fn)}.so"
        os.utime(artifact, (1000.0, 1000.0))
        n = SimpleNamespace(code={}, extra={})
        codegen.prepare(n, {"f": (fn, lambda ext: None)})  # type: ignore[arg-type]
        assert n.code == {"f": "compiled"}  # loaded from the cache …
        assert artifact.stat().st_mtime > time.time() - 60  # … and marked used
    finally:
        codegen.configure("off")


def test_min_time_runs_ipopt_on_compiled_node_derivatives_with_the_vms_numbers(compiling) -> None:
    """min_time (on the straight path, on a tripod: the smallest Hessian, a quarter of the six
    legs' compile) compiles Ipopt's node Jacobian and Lagrangian Hessian and builds its solver
    again over them: the same iterations, T and motion as on the VM, and the same Hessian at
    random points."""
    tripod = Stance.default(PHX, ("RF", "LM", "RR"))
    pr = PlanningProblem.create(
        PHX, G, objective="min_time", follow_path=True, budget_s=60.0, stance=tripod
    )
    codegen.configure("off")
    CACHE.clear()
    vm = plan(pr, "optimal")
    assert vm.ok, vm.message
    codegen.configure("auto")
    CACHE.clear()
    nlp = _built(pr)
    nodes = nlp.extra["derivatives_sx"]
    assert set(nodes) == {"node_jac", "node_hess"}
    assert codegen.wait(600)
    fast = plan(pr, "optimal")  # the first solve takes the compiled code
    assert fast.ok, fast.message
    for r in fast.details["round_log"]:
        assert r["node_code"] == {"node_jac": "compiled", "node_hess": "compiled"}, r
    assert [r["iterations"] for r in fast.details["round_log"]] == [
        r["iterations"] for r in vm.details["round_log"]
    ]
    assert fast.duration == pytest.approx(vm.duration, rel=1e-12)
    t = np.linspace(0.0, vm.duration, 301)
    np.testing.assert_allclose(fast.motion(t).q, vm.motion(t).q, rtol=0, atol=1e-9)
    ext = codegen._load(nodes["node_hess"], compiling / f"{codegen.key(nodes['node_hess'])}.so")
    assert ext is not None
    rng = np.random.default_rng(3)
    f = nodes["node_hess"]
    p, dy = _params(pr, nlp)
    for _ in range(3):  # node states about the start, the request's parameters, random weights
        v = rng.uniform(-1.0, 1.0, f.size1_in(0))
        v[:dy] *= 0.05
        args = [v, p, rng.normal(size=f.size1_in(2)), rng.normal()]
        want = np.asarray(f(*args))
        assert np.all(np.isfinite(want)) and np.abs(want).max() > 0
        np.testing.assert_allclose(np.asarray(ext(*args)), want, rtol=1e-12, atol=1e-12)


def test_a_large_function_is_generated_and_compiled_its_own_way(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Over ``LARGE`` instructions (here lowered) a function's work is one array and its flags
    leave out the slow passes; its code gives the VM's numbers."""
    ca = casadi()
    x = ca.SX.sym("x", 4)
    y = x
    for k in range(30):
        y = ca.sin(y) * ca.cos(y[::-1]) + k
    fn = ca.Function("large_node", [x], [y])
    small = ca.Function("small_node", [x], [x * 2])
    monkeypatch.setattr(codegen, "LARGE", fn.n_instructions() - 1)
    assert codegen._how(fn) == (codegen.LARGE_OPTIONS, codegen.LARGE_FLAGS)
    assert codegen._how(small) == (codegen.CODE_OPTIONS, codegen.FLAGS)
    assert codegen.key(fn) != codegen.key(ca.Function("large_node", [x], [y + 1]))
    source = codegen._generate(fn, "large_node_src", tmp_path)
    assert "casadi_real a0" not in source.read_text()  # no local variable per instruction
    box: dict = {}
    try:
        codegen.configure("auto", tmp_path, shutil.which("cc") or shutil.which("gcc"))
        n = SimpleNamespace(code={}, extra={})
        codegen.prepare(n, {"f": (fn, lambda ext: box.setdefault("f", ext))})  # type: ignore[arg-type]
        assert codegen.wait(120)
        near = time.perf_counter() + codegen.ADOPT_RESERVE_S / 2
        codegen.adopt(n, near)  # type: ignore[arg-type]
        assert n.code == {"f": "vm"} and not box  # too close to its deadline: later
        codegen.adopt(n)  # type: ignore[arg-type]
        assert n.code == {"f": "compiled"}
        v = np.linspace(0.1, 0.4, 4)
        np.testing.assert_array_equal(np.asarray(box["f"](v)), np.asarray(fn(v)))
    finally:
        codegen.configure("off")
