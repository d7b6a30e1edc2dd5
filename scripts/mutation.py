"""Mutation testing of the safety-critical code with cosmic-ray, on a seeded sample of mutants.

Not part of CI (it runs the relevant tests once per mutant). For every target file it

1. copies the working tree (tracked and untracked, not ignored files) to a scratch directory —
   cosmic-ray mutates files in place, so the checkout you work in is never touched;
2. enumerates the mutants with ``cosmic-ray init`` and keeps those of the comparison, logic and
   arithmetic operators (the classes the verifier's correctness depends on);
3. draws a sample of ``--per-file`` of them with ``--seed`` (the same seed and the same code give
   the same sample) and marks the rest skipped;
4. runs ``cosmic-ray exec`` with that file's relevant tests (``-x``: the first failure kills);
5. prints the score per file, writes JSON with every surviving mutant's diff.

Usage::

    pip install cosmic-ray
    python scripts/mutation.py --seed 7 --per-file 40 --jobs 2 --out mutation.json
    python scripts/mutation.py --only planners/verify.py --seed 3

A mutant the tests cannot tell from the original (an equivalent mutant, e.g. ``x ** 2`` →
``x * x``-like rewrites, or ``<`` → ``<=`` on a quantity that is never exactly equal) counts as
survived here; the closing note of the work that raised the score lists the ones judged
equivalent, with the reason.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent

# Target file → its relevant tests, the fastest and most direct first (``-x`` stops at the first
# failure, so a killed mutant costs little; a survivor costs the whole list).
TARGETS: dict[str, list[str]] = {
    "planners/consistency.py": [
        "tests/test_consistency.py",
        "tests/test_resolution.py",
        "tests/test_verify.py",
    ],
    "planners/verify.py": [
        "tests/test_limits_edges.py",
        "tests/test_consistency.py",
        "tests/test_verify_report.py",
        "tests/test_verify.py",
        "tests/test_dynamics.py",
        "tests/test_resolution.py",
    ],
    "planners/kinematics.py": [
        "tests/test_kinematics_edges.py",
        "tests/test_kinematics.py",
        "tests/test_pose.py",
        "tests/test_verify.py",
        "tests/test_limits_edges.py",
    ],
    "planners/pose.py": [
        "tests/test_pose.py",
        "tests/test_pose_edges.py",
        "tests/test_kinematics.py",
        "tests/test_verify.py",
    ],
    "planners/trajectory.py": [
        "tests/test_trajectory.py",
        "tests/test_verify.py",
        "tests/test_consistency.py",
        "tests/test_resolution.py",
        "tests/test_dynamics.py",
    ],
    "planners/workspace/grid.py": [
        "tests/test_workspace_edges.py",
        "tests/test_workspace.py",
    ],
    "planners/workspace/queries.py": [
        "tests/test_workspace_edges.py",
        "tests/test_workspace.py",
        "tests/test_backend_common.py",
    ],
    "planners/statics.py": [
        "tests/test_statics.py",
        "tests/test_dynamics.py",
        "tests/test_verify.py",
        "tests/test_verify_report.py",
    ],
    "planners/backends/kit.py": [
        "tests/test_backend_common.py",
        "tests/test_dynamics.py",
        "tests/test_backend_internals.py",
        "tests/test_toppra.py",
        "tests/test_quintic.py",
    ],
    "planners/backends/quintic.py": [
        "tests/test_quintic_search.py",
        "tests/test_quintic.py",
        "tests/test_resolution.py",
    ],
    "planners/backends/baselines.py": [
        "tests/test_baselines.py",
        "tests/test_resolution.py",
    ],
    **{
        f"planners/backends/toppra/{m}.py": [
            "tests/test_backend_internals.py",
            "tests/test_toppra.py",
        ]
        for m in ("backend", "path")
    },
    **{
        f"planners/backends/ruckig/{m}.py": [
            "tests/test_ruckig.py",
            "tests/test_backend_internals.py",
        ]
        for m in ("backend", "limits", "profile")
    },
    **{
        f"planners/backends/optimal/{m}.py": ["tests/test_optimal_rows.py", "tests/test_optimal.py"]
        for m in ("backend", "layout", "model", "sampler", "solvers", "transcription")
    },
}

# Comparison, logic and arithmetic mutants. Bit-wise and shift replacements of float arithmetic
# are left out: numpy raises on them, so they only inflate the score.
_ARITH = "(Add|Sub|Mul|Div|FloorDiv|Mod|Pow)"
OPERATORS = re.compile(
    r"core/("
    rf"ReplaceBinaryOperator_{_ARITH}_{_ARITH}"
    r"|ReplaceComparisonOperator_(Eq|NotEq|Lt|LtE|Gt|GtE)_(Eq|NotEq|Lt|LtE|Gt|GtE)"
    r"|ReplaceComparisonOperator_(Is|IsNot)_(Is|IsNot)"
    r"|ReplaceUnaryOperator_(USub_UAdd|Delete_USub|Delete_Not)"
    r"|AddNot|ReplaceTrueWithFalse|ReplaceFalseWithTrue|ReplaceAndWithOr|ReplaceOrWithAnd"
    r"|ReplaceBreakWithContinue|ZeroIterationForLoop"
    r")$"
)

PYTEST = (
    # -n 0: one pytest process per mutant (--jobs runs mutants side by side instead)
    "{python} -m pytest -x -q -n 0 -p no:cacheprovider -p _hypothesis_pytestplugin "
    "-W ignore::pytest.PytestConfigWarning "
    "--hypothesis-seed=0 {tests}"
)


def _is_signature_star(source: list[str], start: tuple[int, int]) -> bool:
    """A bare ``*`` of a parameter list (keyword-only marker): not arithmetic; cosmic-ray's
    ``*`` → ``/`` turns it into a positional-only marker, which no caller here notices."""
    line = source[start[0] - 1]
    before, after = line[: start[1]].rstrip(), line[start[1] + 1 :].lstrip()
    return (
        line[start[1] : start[1] + 1] == "*"
        and after[:1] in (",", ")")
        and (before == "" or before[-1:] in ("(", ","))
    )


def _cosmic_ray(verb: str, config: Path, session: Path, work: Path, env: dict) -> None:
    subprocess.run(
        ["cosmic-ray", verb, str(config), str(session)],
        cwd=work,
        check=True,
        env=env,
        capture_output=True,
    )


def _copy_tree(dest: Path) -> None:
    files = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard"],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    for rel in files:
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def _run_target(target: str, tests: list[str], seed: int, per_file: int, timeout: float) -> dict:
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    work = Path(tempfile.mkdtemp(prefix="hexapose-mut-"))
    try:
        _copy_tree(work)
        tests = [t for t in tests if (work / t).exists()]
        cmd = PYTEST.format(python=sys.executable, tests=" ".join(tests))
        config = work / "cr.toml"
        config.write_text(
            "[cosmic-ray]\n"
            f'module-path = "{target}"\n'
            f"timeout = {timeout}\n"
            "excluded-modules = []\n"
            f"test-command = {json.dumps(cmd)}\n"
            '[cosmic-ray.distributor]\nname = "local"\n'
        )
        session = work / "session.sqlite"
        env = {**os.environ, "PYTEST_DISABLE_PLUGIN_AUTOLOAD": "1", "PYTHONHASHSEED": "0"}
        env["PYTHONPATH"] = str(work)
        _cosmic_ray("init", config, session, work, env)
        with use_db(str(session), WorkDB.Mode.open) as db:
            source = (work / target).read_text().splitlines()
            items = sorted(
                (
                    it
                    for it in db.pending_work_items
                    if OPERATORS.match(it.mutations[0].operator_name)
                    and not _is_signature_star(source, it.mutations[0].start_pos)
                ),
                key=lambda it: (it.mutations[0].start_pos, it.mutations[0].operator_name),
            )
            population = len(items)
            keep = {
                it.job_id for it in random.Random(seed).sample(items, min(per_file, population))
            }
            skip = [it.job_id for it in db.pending_work_items if it.job_id not in keep]
            db.set_multiple_results(skip, WorkResult(worker_outcome=WorkerOutcome.SKIPPED))
        baseline = subprocess.run(cmd, shell=True, cwd=work, env=env, capture_output=True)
        if baseline.returncode != 0:
            raise RuntimeError(
                f"{target}: the tests fail on the unmutated code:\n{baseline.stdout}"
            )
        t0 = time.monotonic()
        _cosmic_ray("exec", config, session, work, env)
        survivors: list[dict[str, Any]] = []
        run = killed = 0
        with use_db(str(session), WorkDB.Mode.open) as db:
            for item, result in db.completed_work_items:
                if item.job_id not in keep:
                    continue
                run += 1
                if result.is_killed:
                    killed += 1
                else:
                    m = item.mutations[0]
                    survivors.append(
                        {
                            "line": m.start_pos[0],
                            "operator": m.operator_name.removeprefix("core/"),
                            "diff": result.diff,
                        }
                    )
        survivors.sort(key=lambda s: s["line"])
        return {
            "file": target,
            "population": population,
            "run": run,
            "killed": killed,
            "score": killed / run if run else None,
            "seconds": round(time.monotonic() - t0, 1),
            "survivors": survivors,
        }
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="seed of the mutant sample")
    ap.add_argument("--per-file", type=int, default=40, help="mutants sampled per file")
    ap.add_argument("--jobs", type=int, default=2, help="files run at the same time")
    ap.add_argument("--timeout", type=float, default=240.0, help="s per mutant's test run")
    ap.add_argument("--only", nargs="*", help="target files (default: all)")
    ap.add_argument("--out", type=Path, default=Path("mutation.json"))
    args = ap.parse_args(argv)
    if shutil.which("cosmic-ray") is None:
        print("cosmic-ray is not installed: pip install cosmic-ray", file=sys.stderr)
        return 2
    targets = args.only or list(TARGETS)
    unknown = [t for t in targets if t not in TARGETS]
    if unknown:
        print(f"unknown target(s) {unknown}; known: {list(TARGETS)}", file=sys.stderr)
        return 2
    with cf.ThreadPoolExecutor(args.jobs) as pool:
        futures = [
            pool.submit(_run_target, t, TARGETS[t], args.seed, args.per_file, args.timeout)
            for t in targets
        ]
        results = []
        for f in cf.as_completed(futures):
            r = f.result()
            results.append(r)
            print(f"done {r['file']}: {r['killed']}/{r['run']} killed", file=sys.stderr, flush=True)
            args.out.write_text(json.dumps({"seed": args.seed, "results": results}, indent=1))
    results.sort(key=lambda r: targets.index(r["file"]))
    print(f"seed {args.seed}, up to {args.per_file} mutants per file")
    print(f"{'file':<34} {'mutants':>8} {'run':>5} {'killed':>7} {'score':>7} {'s':>7}")
    for r in results:
        score = "-" if r["score"] is None else f"{100 * r['score']:.0f} %"
        print(
            f"{r['file']:<34} {r['population']:>8} {r['run']:>5} {r['killed']:>7} "
            f"{score:>7} {r['seconds']:>7}"
        )
    for r in results:
        for s in r["survivors"]:
            print(f"  survived {r['file']}:{s['line']} {s['operator']}")
    args.out.write_text(json.dumps({"seed": args.seed, "results": results}, indent=1))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
