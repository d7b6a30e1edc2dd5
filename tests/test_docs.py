"""Docs that cannot drift: every fenced shell and Python block of README.md and docs/*.md runs
here against a fresh ``hexapose serve`` on loopback, and what each block documents is asserted —
every command exits 0 (or the code its ``# exit N`` says) and prints every line shown after
``# →``. A new block is covered without new test code; a block that must not run (an install, a
long benchmark) says so on the line above it: ``<!-- docs-test: skip: why -->``. Inline commands
in the prose (``hexapose …``, ``curl …``) must also appear in a tested block."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from live import live_server_proc

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)
SKIP = re.compile(r"<!-- docs-test: skip: (.+?) -->\s*$")
SERVICE = re.compile(r"(http://)?(localhost|127\.0\.0\.1):8000")


@dataclass
class Block:
    page: Path
    line: int
    lang: str
    code: str
    skip: str | None

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


@dataclass
class Command:
    text: str
    exit: int = 0
    expect: list[str] = field(default_factory=list)


def blocks() -> list[Block]:
    out = []
    for page in PAGES:
        text = page.read_text()
        for m in FENCE.finditer(text):
            if m.group(1) not in ("sh", "bash", "console", "python"):
                continue
            line = text[: m.start()].count("\n") + 1
            before = text[: m.start()].rstrip("\n").rsplit("\n", 1)[-1]
            skip = SKIP.search(before)
            out.append(Block(page, line, m.group(1), m.group(2), skip.group(1) if skip else None))
    return out


def commands(code: str) -> list[Command]:
    """Shell lines (backslash continuations joined), their ``# exit N`` and ``# →`` lines."""
    out: list[Command] = []
    pending = ""
    for raw in code.splitlines():
        stripped = raw.strip()
        if stripped.startswith("# →"):
            out[-1].expect.append(stripped[len("# →") :].strip())
            continue
        if not stripped or stripped.startswith("#"):
            continue
        if stripped.endswith("\\"):
            pending += stripped[:-1] + " "
            continue
        text = pending + stripped
        pending = ""
        code_exit = re.search(r"\s+#\s*exit (\d+)\s*$", text)
        exit_code = int(code_exit.group(1)) if code_exit else 0
        text = re.sub(r"\s+#\s*exit \d+\s*$", "", text)
        out.append(Command(text, exit_code))
    return out


def expectations(code: str) -> list[str]:
    return [
        ln.strip()[len("# →") :].strip() for ln in code.splitlines() if ln.strip().startswith("# →")
    ]


BLOCKS = blocks()


@pytest.fixture(scope="module")
def service():
    """A fresh ``hexapose serve``, as the docs start it, on a free loopback port."""
    with live_server_proc() as (url, _):
        yield url


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """A fresh folder to run in, seeing the repository's folders as a reader's clone does."""
    for name in ("docs", "bench", "scripts", "tests"):
        (tmp_path / name).symlink_to(ROOT / name)
    return tmp_path


def _env(url: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "HEXAPOSE_URL"}
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    return env


def _local(url: str, text: str) -> str:
    host_port = url.split("//", 1)[1]
    return SERVICE.sub(lambda m: (m.group(1) or "") + host_port, text)


@pytest.mark.parametrize("block", BLOCKS, ids=[b.id for b in BLOCKS])
def test_every_block_runs_as_documented(block: Block, service: str, workdir: Path) -> None:
    if block.skip is not None:
        pytest.skip(block.skip)
    env = _env(service)
    if block.lang == "python":
        script = workdir / "snippet.py"
        script.write_text(_local(service, block.code))
        p = subprocess.run(
            [sys.executable, str(script)],
            cwd=workdir,
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert p.returncode == 0, p.stderr
        for line in expectations(block.code):
            assert line in p.stdout, (line, p.stdout)
        return
    cmds = commands(block.code)
    assert cmds, f"{block.id}: a shell block with no command"
    for cmd in cmds:
        p = subprocess.run(
            _local(service, cmd.text),
            shell=True,
            executable="/bin/bash",
            cwd=workdir,
            env=env,
            capture_output=True,
            text=True,
            timeout=180,
        )
        assert p.returncode == cmd.exit, (cmd.text, p.returncode, p.stdout[-800:], p.stderr[-800:])
        for line in cmd.expect:
            assert line in p.stdout, (cmd.text, line, p.stdout[-2000:])
        if cmd.exit == 2:  # bad input: one line naming the option
            err = [ln for ln in p.stderr.splitlines() if ln.strip()]
            assert len(err) == 1 and err[0].startswith("error: --"), p.stderr


INLINE = re.compile(r"`((?:hexapose|curl) [^`]+)`")
RUN_ELSEWHERE = {  # inline commands that run in a test of their own
    "hexapose serve": "this module's fixture: the service every block runs against",
    "hexapose view": "tests/test_viewer.py",
    "hexapose serve --workers N": "tests/test_listeners.py",
    "hexapose plan --backend cubic --cubic-seconds 1.75": "tests/test_example_backend.py",
}


def test_inline_commands_are_in_a_tested_block() -> None:
    """Every ``hexapose …``/``curl …`` in the prose has its words in a command that runs."""
    tested = [
        set(c.text.split())
        for b in BLOCKS
        if b.skip is None and b.lang != "python"
        for c in commands(b.code)
    ]
    missing = []
    for page in PAGES:
        prose = FENCE.sub("", page.read_text())
        for m in INLINE.finditer(prose):
            if "|" in m.group(1) or m.group(1) in RUN_ELSEWHERE:  # a synopsis, or run elsewhere
                continue
            words = set(m.group(1).replace("…", "").split()) - {"FILE", "NAME", "N", "URL"}
            if not any(words <= t for t in tested):
                missing.append(f"{page.name}: {m.group(1)}")
    assert not missing, missing


def test_shell_blocks_need_bash_and_curl() -> None:
    assert shutil.which("curl"), "the docs' curl examples need curl"


MEASURED = re.compile(
    r"<!-- measured: (?P<cmd>python [^;]+); (?P<machine>[^>]+ on \d+ cores?[^>]*) -->"
)
FIGURE = re.compile(
    r"about \d|\d+(\.\d+)?\s?% (slower|faster)|\d+–\d+ (minutes|ms|s)\b|tens of (ms|seconds)"
    r"|took \d|\bp(50|95|99)\b[^|\n]*\d|\d\s?(ms|req/s)\b"
)
TABLE_TIMES = re.compile(r"^\s*\|.*\b(ms|p50|p99|req/s|build s|cold|warm)\b.*\|\s*$", re.M)
SPEC = re.compile(r"\d\s?ms (apart|floor)|≤ \d+ ms|\d ms\)|target|at \d+ req/s|a 1 ms|1 ms,")


def test_every_figure_names_its_command_and_machine() -> None:
    """A measured figure (a time, a rate, a percentage faster or slower) sits in a paragraph or
    table that names the command that produced it and the machine, in a marker comment
    ``<!-- measured: python …; CPU model on N cores -->`` in it or just above it."""
    bare = []
    for page in PAGES:
        paragraphs = re.split(r"\n\s*\n", FENCE.sub("", page.read_text()))
        for k, para in enumerate(paragraphs):
            text = SPEC.sub("", para)
            if not (FIGURE.search(text) or TABLE_TIMES.search(text)):
                continue
            near = para + (paragraphs[k - 1] if k else "")
            marker = MEASURED.search(near)
            if marker is None:
                bare.append(f"{page.name}: {para.strip()[:90]}")
    assert not bare, bare
