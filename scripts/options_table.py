"""The back-ends' options table of docs/planning.md, from the options each back-end declares.

``python scripts/options_table.py`` rewrites the table between its two marker comments;
``--check`` exits 1 when the page differs from what the declarations give (run by the tests).
"""

from __future__ import annotations

import sys
from pathlib import Path

from _generated import write_or_check

PAGE = Path(__file__).resolve().parent.parent / "docs" / "planning.md"
START, END = "<!-- options-table:start -->", "<!-- options-table:end -->"


def table() -> str:
    from planners.planning import option_specs

    rows = [
        "| option | back-ends | kind | default | range or choices | what |",
        "|---|---|---|---|---|---|",
    ]
    for name, (spec, owners) in option_specs().items():
        if spec.choices:
            allowed = ", ".join(f"`{c}`" for c in spec.choices)
        elif spec.ge is not None or spec.le is not None:
            allowed = f"{spec.ge:g} … {spec.le:g}"
        else:
            allowed = "true, false" if spec.kind == "bool" else ""
        default = "null" if spec.default is None else f"`{spec.default}`".lower()
        if spec.nullable and spec.default is not None:
            allowed += ", null"
        what = spec.help.split(": ", 1)[-1]
        rows.append(
            f"| `{name}` | {', '.join(owners)} | {spec.kind} | {default} | {allowed} | {what} |"
        )
    return "\n".join(rows)


def render(text: str) -> str:
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{START}\n{table()}\n{END}{tail}"


def main(argv: list[str]) -> int:
    return write_or_check(PAGE, render(PAGE.read_text()), argv, " (its options table)")


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
