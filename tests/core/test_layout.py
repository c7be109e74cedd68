"""The package's layout: what runs on board (homotopy_core.approach) stands on its own.

- every public name of ``homotopy_core.__all__`` is importable from the top level;
- the on-board path imports neither the paper's second example (``direct``), nor the numpy references
  (``reference``), nor the tools (``cli``, ``figures``), nor any plotting or ROS module;
- no module imports a private name (``_x``) from another module: private modules of the compiled path
  (``approach._kernels`` ...) are imported whole by their own package, never a private function or class.
"""

from __future__ import annotations

import ast
from pathlib import Path

import homotopy_core

PACKAGE = Path(homotopy_core.__file__).parent
ON_BOARD_FORBIDDEN = ("homotopy_core.direct", "homotopy_core.reference", "homotopy_core.cli", "homotopy_core.figures",
                      "matplotlib", "rclpy")


def _imports(path: Path) -> list[tuple[str, list[str]]]:
    """(absolute module, imported names) of every import statement of a module of the package."""
    package = ".".join(("homotopy_core", *path.relative_to(PACKAGE).parent.parts))
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package.rsplit(".", node.level - 1)[0] if node.level else ""
            module = ".".join(p for p in (base, node.module or "") if p)
            out.append((module, [a.name for a in node.names]))
    return out


def test_every_public_name_is_importable_from_the_top_level() -> None:
    missing = [name for name in homotopy_core.__all__ if not hasattr(homotopy_core, name)]
    assert not missing


def test_the_on_board_path_imports_no_reference_example_tool_or_plotting() -> None:
    for path in sorted((PACKAGE / "approach").glob("*.py")):
        for module, _ in _imports(path):
            assert not module.startswith(ON_BOARD_FORBIDDEN), f"{path.name} imports {module}"


def test_no_private_name_is_imported_across_modules() -> None:
    for path in sorted(PACKAGE.rglob("*.py")):
        for module, names in _imports(path):
            private = [n for n in names if n.startswith("_") and not (PACKAGE / f"{n}.py").exists()
                       and not (PACKAGE / module.removeprefix("homotopy_core").lstrip(".").replace(".", "/")
                                / f"{n}.py").exists()]
            assert not private, f"{path.relative_to(PACKAGE)} imports {private} from {module}"
