"""One rule for the files the scripts generate from the code: write them, or with ``--check``
exit 1 when the committed file differs from what the code gives (the tests run the checks)."""

from __future__ import annotations

import sys
from pathlib import Path


def write_or_check(path: Path, text: str, argv: list[str], what: str = "") -> int:
    """Write ``text`` to ``path`` (exit code 0), or with ``--check`` in ``argv`` compare them."""
    script = Path(sys.argv[0]).name
    if "--check" in argv:
        if not path.exists() or path.read_text() != text:
            sys.stderr.write(f"{path}{what} is out of date: run python scripts/{script}\n")
            return 1
        return 0
    path.write_text(text)
    sys.stdout.write(f"wrote {path}{what}\n")
    return 0
