"""The code's own rules that import-linter does not see: no private name (leading underscore) is imported from
another module of the project."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("fem", "dem", "compare", "reports", "curves", "atomicfiles", "plotting")


def project_modules():
    for package in PACKAGES:
        yield from sorted((ROOT / package).rglob("*.py"))


def private_imports(path: Path) -> list[str]:
    """``from X import _name`` of a project module X (absolute or relative) in the file at ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if not isinstance(node, ast.ImportFrom) or node.module == "__future__":
            continue
        ours = node.level > 0 or (node.module or "").split(".")[0] in PACKAGES
        for alias in node.names:
            if ours and alias.name.startswith("_") and not alias.name.startswith("__"):
                where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path.name
                found.append(f"{where}:{node.lineno}: {alias.name} from {node.module or '.'}")
    return found


def test_the_rule_sees_a_private_import(tmp_path):
    sample = tmp_path / "sample.py"
    sample.write_text("from compare.gap.fit import _Problem\nfrom .cases import Case, _hidden\nfrom os import _exit\n")
    assert [line.split(": ", 1)[1] for line in private_imports(sample)] == ["_Problem from compare.gap.fit",
                                                                            "_hidden from cases"]


def test_no_private_name_is_imported_across_modules():
    assert [line for path in project_modules() for line in private_imports(path)] == []
