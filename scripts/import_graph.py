"""The project's import graph, read from the code with ``ast``, and its picture.

``python scripts/import_graph.py`` writes docs/architecture.svg: one box per component (a module
of the core, a back-end package, a part of the service), stacked in layers so that every arrow
(A imports B) points down; ``--check`` exits 1 when the committed picture differs from what the
code gives (the test suite runs the check). tests/test_architecture.py uses the same graph to
fail on an import cycle or an import from the core into the service.
"""

from __future__ import annotations

import ast
import sys
from html import escape
from pathlib import Path

from _generated import write_or_check

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = {
    "planners": ROOT / "planners",
    "app": ROOT / "app",
    "hexapose_client": ROOT / "sdk" / "hexapose_client",
}
OUT = ROOT / "docs" / "architecture.svg"
# components: a module path is drawn as the first of these prefixes it starts with, else as
# itself without its last part when that is a package's module (planners.backends.optimal.x)
COMPONENTS = (
    "hexapose_client",
    "app.cli",
    "app.service",
    "app.routes",
    "planners.backends.optimal",
    "planners.backends.toppra",
    "planners.backends.ruckig",
    "planners.workspace",
    "planners.presets",
    "planners.sweep",
)
LAYER = {"hexapose_client": "SDK", "app": "service", "planners.backends": "back-ends"}


def modules() -> dict[str, Path]:
    """Every module of the three packages by dotted name."""
    out = {}
    for pkg, root in PACKAGES.items():
        for path in sorted(root.rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join((pkg, *parts))] = path
    return out


def is_package(name: str, mods: dict[str, Path]) -> bool:
    return mods[name].name == "__init__.py"


def imports(name: str, mods: dict[str, Path]) -> set[str]:
    """Project modules ``name`` imports, at any level, outside ``if TYPE_CHECKING`` blocks."""
    tree = ast.parse(mods[name].read_text())
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip |= {id(n) for n in ast.walk(node)}
    base = name.split(".") if is_package(name, mods) else name.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            stem = base[: len(base) - node.level + 1] if node.level else []
            mod = ".".join([*stem, *(node.module.split(".") if node.module else [])])
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        else:
            continue
        found |= {t for t in targets if t in mods and t != name}
    return found


def graph() -> dict[str, set[str]]:
    """Module → the project modules it imports."""
    mods = modules()
    return {name: imports(name, mods) for name in mods}


def component(name: str) -> str:
    for c in COMPONENTS:
        if name == c or name.startswith(c + "."):
            return c
    return name


def component_graph() -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for a, bs in graph().items():
        ca = component(a)
        out.setdefault(ca, set())
        out[ca] |= {component(b) for b in bs if component(b) != ca}
    return out


def reduced(g: dict[str, set[str]]) -> dict[str, set[str]]:
    """Without the arrows another path implies (the transitive reduction of an acyclic graph)."""

    def reach(n: str) -> set[str]:
        seen, todo = set(), list(g[n])
        while todo:
            m = todo.pop()
            if m not in seen:
                seen.add(m)
                todo.extend(g[m])
        return seen

    far = {n: set().union(*(reach(m) for m in g[n])) if g[n] else set() for n in g}
    return {n: {m for m in g[n] if m not in far[n]} for n in g}


def layers(g: dict[str, set[str]]) -> dict[str, int]:
    """Floor of each node: 0 for what imports nothing, else one above what it imports."""
    floor: dict[str, int] = {}

    def f(n: str, seen: tuple[str, ...] = ()) -> int:
        if n not in floor:
            if n in seen:
                raise ValueError(f"import cycle through {n}")
            floor[n] = 1 + max((f(m, (*seen, n)) for m in g[n]), default=-1)
        return floor[n]

    for n in sorted(g):
        f(n)
    return floor


def _colour(name: str) -> str:
    for prefix, colour in (
        ("hexapose_client", "#e4dcf4"),
        ("app", "#f6dde3"),
        ("planners.backends", "#dbe7f5"),
    ):
        if name.startswith(prefix):
            return colour
    return "#e8eef3"


def render() -> str:
    """The SVG: floors from the bottom up, boxes in name order, arrows from box to box."""
    g = reduced(component_graph())
    floor = layers(g)
    rows: dict[int, list[str]] = {}
    for n in sorted(g):
        rows.setdefault(floor[n], []).append(n)
    w, h, gap_x, gap_y = 190, 30, 14, 60
    width = max(len(r) for r in rows.values()) * (w + gap_x) + gap_x
    top = max(rows)
    height = (top + 1) * (h + gap_y) + 40
    pos = {}
    for k, names in rows.items():
        y = 30 + (top - k) * (h + gap_y)
        x0 = (width - len(names) * (w + gap_x) + gap_x) / 2
        for i, n in enumerate(names):
            pos[n] = (x0 + i * (w + gap_x), y)
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height}" '
        f'viewBox="0 0 {width:.0f} {height}" font-family="sans-serif" font-size="11">',
        "<!-- generated by scripts/import_graph.py from the code's imports; do not edit -->",
        '<defs><marker id="a" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="6" '
        'markerHeight="6" orient="auto"><path d="M0,0 L10,5 L0,10 z" fill="#667"/></marker>'
        "</defs>",
        '<rect width="100%" height="100%" fill="white"/>',
        '<text x="10" y="18" font-size="13">hexapose: imports (arrow A → B: A imports B), '
        "every arrow points down; arrows implied by a longer way are left out</text>",
    ]
    for a in sorted(g):
        xa, ya = pos[a]
        for b in sorted(g[a]):
            xb, yb = pos[b]
            out.append(
                f'<line x1="{xa + w / 2:.1f}" y1="{ya + h}" x2="{xb + w / 2:.1f}" y2="{yb}" '
                'stroke="#889" stroke-width="0.8" marker-end="url(#a)"/>'
            )
    for n in sorted(g):
        x, y = pos[n]
        out.append(
            f'<rect x="{x:.1f}" y="{y}" width="{w}" height="{h}" rx="4" fill="{_colour(n)}" '
            'stroke="#556"/>'
        )
        out.append(
            f'<text x="{x + w / 2:.1f}" y="{y + h / 2 + 4}" text-anchor="middle">{escape(n)}</text>'
        )
    out.append("</svg>")
    return "\n".join(out) + "\n"


def main(argv: list[str]) -> int:
    return write_or_check(OUT, render(), argv)


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
