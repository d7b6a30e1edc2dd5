"""Write the service's OpenAPI document to openapi/openapi.json (no server needed).

``python scripts/export_openapi.py`` writes it; ``--check`` exits 1 when the file differs from
what the code produces (CI runs the check through the test suite).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from _generated import write_or_check

OUT = Path(__file__).resolve().parent.parent / "openapi" / "openapi.json"


def render() -> str:
    from app.main import create_app
    from app.settings import Settings

    spec = create_app(Settings(max_concurrency=1)).openapi()
    return json.dumps(spec, indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def main(argv: list[str]) -> int:
    return write_or_check(OUT, render(), argv)


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
