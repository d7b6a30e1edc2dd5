"""The active set's node functions as compiled C: CasADi generates the code, the machine's C
compiler builds it, and an on-disk cache keeps it for every process and restart.

The active-set SQP (:mod:`.active`) spends most of its time evaluating two SX functions of one
node: its rows [with τ and ∂τ/∂v] (``node_values``) and one row's gradient (``node_vjp``);
Ipopt, for ``min_time``, much of its own in the node Jacobian and Hessian of its
Lagrangian (``node_jac``, ``node_hess``). CasADi's virtual machine runs them several times
slower than the same code compiled, but the compiler takes seconds per function (the Hessian
tens of seconds), far too long for a request. So:

- :func:`prepare` (when an NLP is built) looks each function up by its key — a hash of the
  function's own serialisation, CasADi's version, the compiler's identity, its flags and the
  code generator's options — in the cache directory and loads it at once where it is there.
  Otherwise a background thread writes its C source (under :data:`SYMBOLIC`) and compiles it
  (the compiler a child process at a lower priority); the NLP runs on the virtual machine
  meanwhile.
- :func:`adopt` (before each solve, under the solver lock) loads what has been compiled
  since, so a structure's later requests run compiled.
- Processes that want the same function at once compile it once: the first takes a lock file,
  the others wait for its artifact. Artifacts are written to a temporary name and renamed, so
  none is ever read half-written.

The same numbers either way: the compiled function is the same SX algorithm (the tests compare
both on random inputs and whole plans). Without a C compiler, or with ``HEXAPOSE_CODEGEN=off``,
everything stays on the virtual machine; :func:`stats` says which and why.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import platform
import shutil
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .layout import Nlp

FLAGS = ("-O1", "-shared", "-fPIC")  # -O2 took longer to compile for no faster code
# A function over LARGE instructions (Ipopt's node Hessian) is generated with its work in one
# array (CasADi's avoid_stack) and compiled without the passes whose alias analysis took most of
# gcc's time on it; its code is still several times faster than the VM's.
LARGE = 30_000
LARGE_FLAGS = (
    *FLAGS,
    "-fno-tree-dse",
    "-fno-dse",
    "-fno-tree-fre",
    "-fno-tree-dominator-opts",
)
COMPILE_TIMEOUT_S = 600.0  # one function; a lock file older than this is taken to be stale
NICENESS = 10  # the compiler yields to the requests on the same cores
POLL_S = 0.2  # how often a process waiting for another's compile looks for its artifact
ADOPT_RESERVE_S = 1.0  # a solve with less time left runs on the code it has
CODE_OPTIONS: dict[str, Any] = {"with_header": False}
LARGE_OPTIONS = {**CODE_OPTIONS, "avoid_stack": True}
MAX_DISK_BYTES = 256 * 2**20  # the cache directory's artifacts; the setting codegen_max_mb sets it


def _default_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "hexapose" / "codegen"


@dataclass
class _State:
    mode: str = field(default_factory=lambda: os.environ.get("HEXAPOSE_CODEGEN", "auto"))
    directory: Path = field(
        default_factory=lambda: (
            Path(os.environ["HEXAPOSE_CODEGEN_DIR"])
            if os.environ.get("HEXAPOSE_CODEGEN_DIR")
            else _default_dir()
        )
    )
    compiler: str | None = field(
        default_factory=lambda: os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    )
    identity: str | None = None  # the compiler's first line of --version; "": unusable
    loaded: int = 0
    compiled: int = 0
    failed: int = 0
    jobs: dict[str, Future[tuple[Path, bool] | None]] = field(default_factory=dict)
    reason: str = ""  # why code is not compiled, where it is not
    max_bytes: int = MAX_DISK_BYTES
    pruned: int = 0  # artifacts this process removed to keep the directory within max_bytes


_STATE = _State()
_LOCK = threading.Lock()
# Held by whatever builds CasADi expressions in this process (an NLP's build, the code
# generator, a solver built again over compiled code): CasADi releases the GIL in its calls and
# its expression graphs are not thread-safe. Solves evaluate functions only; they do not take it.
SYMBOLIC = threading.RLock()
_POOL = ThreadPoolExecutor(max_workers=1, thread_name_prefix="hexapose-codegen")


def configure(
    mode: str | None = None,
    directory: str | os.PathLike[str] | None = None,
    compiler: str | None = None,
    max_bytes: int | None = None,
) -> None:
    """Set the mode (``auto``: compile where a C compiler is found; ``off``), the cache
    directory (default ``$HEXAPOSE_CODEGEN_DIR``, else ``$XDG_CACHE_HOME/hexapose/codegen``),
    the C compiler (default ``$CC``, else ``cc`` or ``gcc`` on the PATH) and the directory's
    bound in bytes (the least recently used artifacts are removed beyond it)."""
    with _LOCK:
        if max_bytes is not None:
            _STATE.max_bytes = max_bytes
        new = (
            _STATE.mode if mode is None else mode,
            _STATE.directory if directory is None else Path(directory),
            _STATE.compiler if compiler is None else compiler,
        )
        if new != (_STATE.mode, _STATE.directory, _STATE.compiler):  # else: nothing to look up
            _STATE.mode, _STATE.directory, _STATE.compiler = new
            _STATE.identity, _STATE.reason = None, ""


def _enabled() -> bool:
    """Whether to compile; sets ``reason`` where not. Called under ``_LOCK``."""
    st = _STATE
    if st.mode == "off":
        st.reason = "off (HEXAPOSE_CODEGEN=off or the setting codegen)"
        return False
    if st.compiler is None:
        st.reason = "no C compiler found (cc, gcc or $CC)"
        return False
    if st.identity is None:  # looked up once per configuration
        try:
            out = subprocess.run(
                [st.compiler, "--version"], capture_output=True, text=True, timeout=30
            )
            if out.returncode != 0:
                raise OSError(f"{st.compiler} --version exited with {out.returncode}")
            st.directory.mkdir(parents=True, exist_ok=True)
            st.identity = (out.stdout.splitlines() or ["?"])[0]
        except (OSError, subprocess.SubprocessError) as e:
            st.identity, st.reason = "", f"the C compiler or the cache directory is unusable: {e}"
    return bool(st.identity)


def key(fn: Any) -> str:
    """The artifact's name: the function's name and a hash of what its code depends on."""
    import casadi

    options, flags = _how(fn)
    with _LOCK:
        _enabled()  # the compiler's identity, looked up once per configuration
    h = hashlib.sha256()
    for part in (
        fn.serialize(),
        casadi.CasadiMeta.version(),
        _STATE.identity or "",
        " ".join(flags),
        repr(sorted(options.items())),
    ):
        h.update(part.encode())
        h.update(b"\0")
    h.update(platform.machine().encode())
    return f"{fn.name()}_{h.hexdigest()[:32]}"  # a C identifier, as CasADi wants


def _how(fn: Any) -> tuple[dict[str, Any], tuple[str, ...]]:
    """The code generator's options and the compiler's flags for ``fn``: by its size."""
    large = fn.is_a("SXFunction") and fn.n_instructions() > LARGE
    return (LARGE_OPTIONS, LARGE_FLAGS) if large else (CODE_OPTIONS, FLAGS)


def _load(fn: Any, path: Path) -> Any | None:
    """The compiled function, checked against ``fn``'s signature; None (and the artifact
    removed) if it does not load or does not match."""
    import casadi

    try:
        ext = casadi.external(fn.name(), str(path))
        same = (ext.n_in(), ext.n_out()) == (fn.n_in(), fn.n_out()) and all(
            ext.sparsity_in(i) == fn.sparsity_in(i) for i in range(fn.n_in())
        )
        if same and all(ext.sparsity_out(i) == fn.sparsity_out(i) for i in range(fn.n_out())):
            with contextlib.suppress(OSError):
                os.utime(path)  # used now: the last to be pruned
            return ext
    except RuntimeError:
        pass
    path.unlink(missing_ok=True)
    return None


def _compile(fn: Any, target: Path, compiler: str) -> tuple[Path, bool] | None:
    """Build ``target`` from ``fn`` (in the background thread: its C source, then the compiler),
    or wait for the process that holds its lock file to: (the artifact's path, whether this
    process compiled it), or None if it failed."""
    lock = target.with_suffix(".lock")
    while True:
        if target.exists():
            return target, False
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            break
        except FileExistsError:
            try:
                if time.time() - lock.stat().st_mtime > COMPILE_TIMEOUT_S:
                    lock.unlink(missing_ok=True)  # its compiler died with its process
            except FileNotFoundError:
                pass
            time.sleep(POLL_S)
    source = None
    try:
        os.close(fd)
        try:
            with SYMBOLIC:
                source = _generate(fn, target.stem, target.parent)
        except (OSError, RuntimeError) as e:  # a full or read-only disk: the VM's code
            with _LOCK:
                _STATE.reason = f"the C source could not be written: {e}"
            return None
        tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        proc = subprocess.Popen(
            [compiler, *_how(fn)[1], str(source), "-o", str(tmp)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        with contextlib.suppress(OSError):  # a platform without priorities: as it is
            os.setpriority(os.PRIO_PROCESS, proc.pid, NICENESS)
        try:
            _, err = proc.communicate(timeout=COMPILE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            return None
        if proc.returncode != 0:
            with _LOCK:
                _STATE.reason = f"the C compiler failed: {err.decode(errors='replace')[:300]}"
            tmp.unlink(missing_ok=True)
            return None
        os.replace(tmp, target)
        _prune(target)
        return target, True
    finally:
        lock.unlink(missing_ok=True)
        if source is not None:
            shutil.rmtree(source.parent, ignore_errors=True)


def _prune(keep: Path) -> None:
    """Remove the least recently used artifacts of ``keep``'s directory (other than ``keep``)
    while they hold more than ``max_bytes`` (a process that loaded one keeps its mapping)."""
    found = []
    for path in keep.parent.glob("*.so"):
        with contextlib.suppress(OSError):
            st = path.stat()
            found.append((st.st_mtime, st.st_size, path))
    total = sum(size for _, size, _ in found)
    with _LOCK:
        limit = _STATE.max_bytes
    for _, size, path in sorted(found):
        if total <= limit:
            break
        if path != keep:
            path.unlink(missing_ok=True)
            total -= size
            with _LOCK:
                _STATE.pruned += 1


def _generate(fn: Any, name: str, directory: Path) -> Path:
    """``fn``'s C source in a temporary file of ``directory``."""
    import casadi

    work = Path(tempfile.mkdtemp(prefix=".src-", dir=directory))
    cg = casadi.CodeGenerator(f"{name}.c", _how(fn)[0])
    cg.add(fn)
    return Path(cg.generate(str(work) + os.sep))


Swap = Callable[[Any], None]  # puts a compiled function in the NLP in place of the VM's


def prepare(nlp: Nlp, functions: dict[str, tuple[Any, Swap]]) -> None:
    """For each of ``functions`` (name → (SX function, swap)): load its compiled code where the
    cache has it, else start compiling it; ``nlp.code`` says which ran (``vm``, ``compiled``)."""
    for name, (fn, swap) in functions.items():
        nlp.code[name] = "vm"
        with _LOCK:
            if not _enabled():
                continue
            directory, compiler = _STATE.directory, _STATE.compiler
        stem = key(fn)
        target = directory / f"{stem}.so"
        if target.exists() and (ext := _load(fn, target)) is not None:
            with SYMBOLIC:
                swap(ext)
            nlp.code[name] = "compiled"
            with _LOCK:
                _STATE.loaded += 1
            continue
        with _LOCK:
            job = _STATE.jobs.get(stem)
        if job is None:
            job = _POOL.submit(_compile, fn, target, str(compiler))
            job.add_done_callback(_counted)
            with _LOCK:
                _STATE.jobs[stem] = job
        nlp.extra.setdefault("codegen", {})[name] = (fn, swap, job)


def _counted(job: Future[tuple[Path, bool] | None]) -> None:
    with _LOCK:
        done = job.result() if job.exception() is None else None
        if done is None:
            _STATE.failed += 1
        elif done[1]:
            _STATE.compiled += 1


def adopt(nlp: Nlp, deadline: float = math.inf) -> None:
    """Put in ``nlp`` what has been compiled for it since it was built (the caller holds the
    solver lock). Not within ``ADOPT_RESERVE_S`` of ``deadline``: building Ipopt again over
    compiled derivatives takes up to a few tenths of a second at 200 nodes, which a request
    short of time leaves to the next."""
    pending = nlp.extra.get("codegen")
    if not pending or time.perf_counter() + ADOPT_RESERVE_S > deadline:
        return
    for name, (fn, swap, job) in list(pending.items()):
        if not job.done():
            continue
        del pending[name]
        done = job.result() if job.exception() is None else None
        with SYMBOLIC:
            ext = None if done is None else _load(fn, done[0])
            if ext is not None:
                swap(ext)
        if ext is not None and done is not None:
            nlp.code[name] = "compiled"
            if not done[1]:  # another process compiled it
                with _LOCK:
                    _STATE.loaded += 1


def wait(timeout: float = COMPILE_TIMEOUT_S) -> bool:
    """Wait for every compile started in this process (benchmarks, tests): True if all ended."""
    with _LOCK:
        jobs = list(_STATE.jobs.values())
    deadline = time.monotonic() + timeout
    for job in jobs:
        try:
            job.exception(timeout=max(0.0, deadline - time.monotonic()))
        except TimeoutError:
            return False
    return True


def stats() -> dict[str, Any]:
    """This process's compiled code: functions loaded from the cache, compiled here, failed,
    compiles still running, the mode, and why code is not compiled where it is not."""
    with _LOCK:
        _enabled()
        return {
            "loaded": _STATE.loaded,
            "compiled": _STATE.compiled,
            "failed": _STATE.failed,
            "pending": sum(not j.done() for j in _STATE.jobs.values()),
            "pruned": _STATE.pruned,
            "mode": _STATE.mode,
            "directory": str(_STATE.directory),
            "reason": _STATE.reason,
        }
