"""The URDF's tree: parsed by yourdfpy, the six 3R chains under the body link, their feet."""

from __future__ import annotations

import io
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FieldError
from ..robot import LEG_NAMES

LEG_PATTERN = r"(?i)(?:^|[^a-z])([lr][fmrbh])(?:$|[^a-z])"  # the leg's token: rf, lm, lr, …
_REAR = {"r": "R", "b": "R", "h": "R", "f": "F", "m": "M"}
REVOLUTE = ("revolute", "continuous")


@dataclass(frozen=True)
class Chain:
    leg: str
    joints: tuple[Any, Any, Any]  # yourdfpy Joint: coxa, femur, tibia
    foot_link: str  # the link the foot point is given in
    foot: np.ndarray  # (3,) in that link's frame


def load(source: str | Path) -> Any:
    """The parsed URDF (yourdfpy), from a path or from URDF text."""
    import yourdfpy  # only here: the importer needs it
    from lxml import etree

    text = str(source)
    try:
        data = text.encode() if text.lstrip().startswith("<") else Path(text).read_bytes()
        root = etree.fromstring(data, etree.XMLParser(resolve_entities=False, no_network=True))
    except OSError as e:
        raise FieldError(("urdf",), f"cannot read {text!r}: {e.strerror}") from e
    except ValueError as e:  # a path with a NUL byte in it
        raise FieldError(("urdf",), f"neither URDF text nor a file name: {e}") from e
    except etree.XMLSyntaxError as e:
        raise FieldError(("urdf",), f"not well-formed XML: {e}") from e
    if root.tag != "robot":
        raise FieldError(("urdf",), f"the root element is <{root.tag}>, not <robot>")
    try:
        return yourdfpy.URDF.load(
            io.BytesIO(data),
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except (ValueError, KeyError, AttributeError, TypeError) as e:
        raise FieldError(("urdf",), f"not a URDF yourdfpy can read: {type(e).__name__}: {e}") from e


def _leg_of(name: str, given: Mapping[str, str] | None) -> str | None:
    if given is not None:
        return given.get(name)
    m = re.search(LEG_PATTERN, name)
    if m is None:
        return None
    token = m.group(1).lower()
    return token[0].upper() + _REAR[token[1]]


def revolute_ancestor(by_child: Mapping[str, Any], link: str) -> Any:
    """The nearest revolute joint above ``link`` (``by_child``: each link's parent joint), or
    None for a link no joint moves."""
    while link in by_child:
        j = by_child[link]
        if j.type in REVOLUTE:
            return j
        link = j.parent
    return None


def chains(
    urdf: Any, body_link: str | None, leg_names: Mapping[str, str] | None, foot: Any
) -> tuple[str, list[Chain], list[str]]:
    """The body link and its six 3R chains, in leg order, with what was assumed."""
    joints = urdf.robot.joints
    by_child = {j.child: j for j in joints}
    below: dict[str, list[Any]] = {}
    for j in joints:
        below.setdefault(j.parent, []).append(j)
    coxas = [
        j for j in joints if j.type in REVOLUTE and revolute_ancestor(by_child, j.parent) is None
    ]
    if body_link is not None and body_link not in urdf.link_map:
        raise FieldError(("body_link",), f"no link {body_link!r} in the URDF")
    if not coxas:
        raise FieldError(("urdf",), "the URDF has no revolute joints: no legs to import")
    if body_link is None:
        parents = sorted({j.parent for j in coxas})
        if len(parents) != 1:
            raise FieldError(
                ("body_link",), f"the first revolute joints hang from {parents}; name one"
            )
        body_link = parents[0]
    coxas = [j for j in coxas if j.parent == body_link]
    if len(coxas) != 6:
        names = [j.name for j in coxas]
        raise FieldError(("urdf",), f"{len(coxas)} legs start at {body_link!r} ({names}), not 6")
    warnings: list[str] = []
    chains = []
    for c in coxas:
        chain, link = [c], c.child
        while True:  # down the chain, fixed joints folded
            nxt = [j for j in below.get(link, []) if j.type in REVOLUTE or _has_revolute(j, below)]
            if not nxt:
                break
            if len(nxt) > 1:
                raise FieldError(
                    ("urdf", link), f"link {link!r} branches into {[j.name for j in nxt]}"
                )
            if nxt[0].type in REVOLUTE:
                chain.append(nxt[0])
            link = nxt[0].child
        if len(chain) != 3:
            raise FieldError(
                ("urdf",), f"the leg from {c.name!r} has {len(chain)} revolute joints, not 3"
            )
        leg = _leg_of(c.name, leg_names) or _leg_of(c.child, leg_names)
        if leg not in LEG_NAMES:
            raise FieldError(
                ("leg_names",),
                f"no leg name for joint {c.name!r} (got {leg!r}): give leg_names, the leg "
                "(RF, RM, RR, LR, LM or LF) of each coxa joint by its name",
            )
        foot_link, p = _foot(chain[2].child, below, foot, warnings)
        chains.append(Chain(leg, (chain[0], chain[1], chain[2]), foot_link, p))
    found = sorted(ch.leg for ch in chains)
    if found != sorted(LEG_NAMES):
        raise FieldError(
            ("leg_pattern",), f"legs found {found}, not one of each of {list(LEG_NAMES)}"
        )
    return body_link, sorted(chains, key=lambda ch: LEG_NAMES.index(ch.leg)), warnings


def _has_revolute(j: Any, below: dict[str, list[Any]]) -> bool:
    return any(k.type in REVOLUTE or _has_revolute(k, below) for k in below.get(j.child, []))


def _foot(
    tibia: str, below: dict[str, list[Any]], foot: Any, warnings: list[str]
) -> tuple[str, np.ndarray]:
    """The foot: the given point in the tibia link's frame, else the deepest fixed child."""
    if foot is not None:
        return tibia, np.asarray(foot, float)
    link = tibia
    while below.get(link):
        fixed = [j for j in below[link] if j.type == "fixed"]
        if len(fixed) != 1:
            break
        link = fixed[0].child
    if link == tibia:
        raise FieldError(
            ("foot",),
            f"the chain ends at link {tibia!r} with no foot frame; give foot: the foot point "
            "(x, y, z) in that link's frame, metres",
        )
    warnings.append(f"foot: the origin of link {link!r}")
    return link, np.zeros(3)
