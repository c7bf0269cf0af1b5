"""The kernels' rules held against the tree (docs/architecture.md, "Kernels"): every numba kernel
of the packages is private, and its docstring documents every one of its parameters."""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("artforms_ros", "servo_sim", "task_sim")


def _kernels():
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            tree = ast.parse(path.read_text())
            for node in tree.body:
                if not isinstance(node, ast.FunctionDef):
                    continue
                for d in node.decorator_list:
                    f = d.func if isinstance(d, ast.Call) else d
                    if (f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")) in ("njit", "jit"):
                        yield path.relative_to(ROOT), node
                        break


def test_every_kernel_is_private_and_documents_every_parameter():
    kernels = list(_kernels())
    assert len(kernels) > 50
    public = [f"{p}:{k.name}" for p, k in kernels if not k.name.startswith("_")]
    assert not public, f"public numba kernels (give them a leading underscore and a validating public face): {public}"
    missing = []
    for p, k in kernels:
        doc = ast.get_docstring(k) or ""
        names = [a.arg for a in k.args.args]
        gone = [a for a in names if not re.search(r"(?<![\w.])%s(?!\w)" % re.escape(a), doc)]
        if gone:
            missing.append(f"{p}:{k.name} {gone}")
    assert not missing, "kernel parameters without a line in the docstring:\n" + "\n".join(missing)
