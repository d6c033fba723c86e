"""The floors of the house stay as ARCHITECTURE.md draws them ("Imports point one way").

``app`` → ``planner`` → ``sim``, nothing imports ``app``, and inside ``sim`` each room imports
only the rooms below it: ``sim.gait`` and ``sim.robot`` neither each other nor anything else
(both share ``sim.angles``, which imports nothing of the project), ``sim.physics`` the robot and
the gait's value types, ``sim.balance`` those three. Every import statement counts, at any depth
(a function's lazy import too), relative ones resolved. The checker is itself tested on made-up
modules, so that it can fail.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("app", "planner", "sim")
_BASE = {"sim", "sim.angles", "sim.fields", "sim.gravity", "sim.reals", "sim.sides"}
#: Room → the rooms it may import (its own always).
ALLOWED: dict[str, set[str]] = {
    "app": {"planner", "sim.gait", "sim.robot", "sim.physics", "sim.balance"} | _BASE,
    "planner": {"sim.gait"} | _BASE,
    "sim.gait": _BASE,
    "sim.robot": _BASE,
    "sim.physics": {"sim.gait", "sim.robot"} | _BASE,
    "sim.balance": {"sim.gait", "sim.robot", "sim.physics"} | _BASE,
    "sim.angles": set(),
    "sim.fields": set(),
    "sim.gravity": set(),
    "sim.reals": set(),
    "sim.sides": set(),
    "sim": _BASE,
}


def room(module: str) -> str:
    """The room of a dotted module name: ``sim.<room>`` inside ``sim``, else its package."""
    parts = module.split(".")
    if parts[0] == "sim" and len(parts) > 1:
        return f"sim.{parts[1]}"
    return parts[0]


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imported(tree: ast.AST, module: str, is_package: bool) -> list[tuple[int, str]]:
    """(line, dotted name) of every project import in ``tree`` (relative ones resolved)."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            if name == "sim":  # ``from sim import physics``: each name is a room of its own
                out += [(node.lineno, f"sim.{a.name}") for a in node.names]
            else:
                out.append((node.lineno, name))
    return [(line, n) for line, n in out if n.split(".")[0] in PACKAGES]


def violations(root: Path) -> list[str]:
    """Every import under ``root`` that points up or sideways against :data:`ALLOWED`."""
    found = []
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            module = _module_name(path, root)
            here = room(module)
            allowed = ALLOWED.get(here)
            tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
            for line, name in _imported(tree, module, path.name == "__init__.py"):
                there = room(name)
                if there == here:
                    continue
                if allowed is None or there not in allowed:
                    rel = path.relative_to(root)
                    found.append(f"{rel}:{line}: {here} imports {name} ({there})")
    return found


def test_no_import_points_up_or_sideways():
    assert violations(ROOT) == []


def test_every_room_of_the_project_has_its_rule():
    rooms = {room(_module_name(p, ROOT)) for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}
    assert rooms <= set(ALLOWED), f"rooms without a rule: {sorted(rooms - set(ALLOWED))}"


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for pkg in PACKAGES:
        (tmp_path / pkg).mkdir(exist_ok=True)
    for rel, text in files.items():
        p = tmp_path / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return tmp_path


def test_the_checker_finds_an_upward_a_sideways_and_a_lazy_relative_import(tmp_path):
    root = _tree(
        tmp_path,
        {
            "planner/bad.py": "from app.session import Session\n",
            "sim/gait/bad.py": "import sim.robot.model\n",
            "sim/robot/lazy.py": "def f():\n    from ..physics import world\n",
            "sim/gait/pkg.py": (
                "from sim import physics\nfrom .. import robot\nfrom sim import angles\n"
            ),
            "sim/physics/ok.py": "from sim.robot.model import NAO\nfrom . import world\n",
            "sim/angles.py": "import math\n",
            "app/ok.py": "from planner import PLANNERS\nfrom sim.angles import wrap_angle\n",
        },
    )
    found = violations(root)
    assert len(found) == 5, found
    assert any("planner/bad.py:1: planner imports app.session" in v for v in found)
    assert any("sim/gait/bad.py:1: sim.gait imports sim.robot.model" in v for v in found)
    assert any("sim/robot/lazy.py:2: sim.robot imports sim.physics" in v for v in found)
    assert "sim/gait/pkg.py:1: sim.gait imports sim.physics (sim.physics)" in found
    assert "sim/gait/pkg.py:2: sim.gait imports sim.robot (sim.robot)" in found


def test_the_base_imports_nothing_of_the_project(tmp_path):
    root = _tree(tmp_path, {"sim/angles.py": "from sim.gait.frames import compose\n"})
    assert violations(root) == ["sim/angles.py:1: sim.angles imports sim.gait.frames (sim.gait)"]
