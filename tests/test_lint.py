"""The code base passes the project's pinned ruff rule set (pyproject.toml [tool.ruff.lint]).

ruff comes with the `test` extra, which the README's test command installs."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_check_is_clean():
    res = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", str(ROOT)],
                         capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stdout + res.stderr


#: function-local imports of the project's own modules still to be moved to module level, in
#: files other engineers were editing when the rule was enforced (session 3): (file, module)
PENDING_LOCAL_IMPORTS = {
    ("solver/fe/deck.py", ".assemble"), ("solver/fe/deck.py", ".nsm"),
    ("solver/fe/families.py", ".families_more"), ("solver/fe/families.py", ".elements_quadratic"),
    ("solver/fe/families.py", ".coords"), ("solver/fe/families_more.py", "."),
    ("solver/fe/families_more.py", ".coords"), ("solver/road_id.py", ".comfort"),
}


def _local_own_imports(path: Path):
    """(line, module) of each import of solver / ride_comfort_node inside a function."""
    tree = ast.parse(path.read_text())
    for fn in ast.walk(tree):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        for node in ast.walk(fn):
            if isinstance(node, ast.ImportFrom):
                mod = "." * node.level + (node.module or "")
                if node.level or mod.split(".")[0] in ("solver", "ride_comfort_node"):
                    yield node.lineno, mod
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.split(".")[0] in ("solver", "ride_comfort_node"):
                        yield node.lineno, a.name


def test_own_modules_are_imported_at_module_level():
    """The developers' guide: the project's own modules are imported at module level; a lazy
    import (a module that needs rclpy, rerun, numba ...) says why in a ``# lazy:`` comment on
    its line or in the comment lines right above it."""
    bad = []
    for path in sorted(p for pkg in ("solver", "ride_comfort_node", "scripts")
                       for p in (ROOT / pkg).rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        lines = path.read_text().splitlines()
        for lineno, mod in _local_own_imports(path):
            k = lineno - 1  # the import's line, then the comment lines right above it
            said = "# lazy:" in lines[k]
            while not said and k > 0 and lines[k - 1].strip().startswith("#"):
                k -= 1
                said = "# lazy:" in lines[k]
            if not said and (rel, mod) not in PENDING_LOCAL_IMPORTS:
                bad.append(f"{rel}:{lineno} {mod}")
    assert not bad, "function-local imports without a '# lazy:' reason: " + ", ".join(bad)
