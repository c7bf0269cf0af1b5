"""docs/architecture.md's module map held against the tree: every module of the three packages,
every script and launch file is listed, every listed file exists, no file is listed twice, and a
module the map calls *core* imports neither rclpy nor a module the map calls *ros* when it is
imported (imports inside functions are the ros side's business: core stays importable without
ROS)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAP = ROOT / "docs" / "architecture.md"
PACKAGES = ("artforms_ros", "servo_sim", "task_sim")
LAYERS = {"core", "ros", "both", "tool"}


def map_rows() -> list[tuple[list[str], str]]:
    """(paths as written, expanded relative to the row's first folder; layer) per map row."""
    section = MAP.read_text().split("## Module map", 1)[1].split("\n## ", 1)[0]
    rows = []
    for line in section.splitlines():
        if not line.startswith("| `"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        base, paths = "", []
        for name in re.findall(r"`([^`]+)`", cells[0]):
            if "/" in name:
                base = name if name.endswith("/") else name.rsplit("/", 1)[0] + "/"
                paths.append(name)
            else:
                paths.append(base + name)
        rows.append((paths, cells[1]))
    return rows


def expand(path: str) -> set[str]:
    if path.endswith("/"):
        return {str(p.relative_to(ROOT)) for p in (ROOT / path).rglob("*.py")}
    if "*" in path:
        return {str(p.relative_to(ROOT)) for p in ROOT.glob(path)}
    return {path} if (ROOT / path).is_file() else set()


def tree() -> set[str]:
    files = {str(p.relative_to(ROOT)) for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")
             if p.name != "__init__.py" and "__pycache__" not in p.parts}
    files |= {str(p.relative_to(ROOT)) for pat in ("scripts/*.py", "scripts/*.sh", "launch/*.py") for p in ROOT.glob(pat)}
    return files


def layer_of() -> dict[str, str]:
    out: dict[str, str] = {}
    for paths, layer in map_rows():
        for p in paths:
            for f in expand(p):
                out.setdefault(f, layer)
    return out


def module_imports(path: Path) -> set[str]:
    """Files (relative to ROOT) or top-level packages a module imports at import time."""
    tree_ = ast.parse(path.read_text())
    pkg = path.relative_to(ROOT).parent
    found: set[str] = set()

    def target(mod: str, level: int) -> str:
        if level:
            base = pkg
            for _ in range(level - 1):
                base = base.parent
            parts = [*base.parts, *mod.split(".")] if mod else list(base.parts)
        else:
            parts = mod.split(".")
        if parts[0] not in PACKAGES:
            return parts[0]
        for cut in range(len(parts), 0, -1):
            cand = Path(*parts[:cut])
            if (ROOT / cand).with_suffix(".py").is_file():
                return str(cand.with_suffix(".py"))
            if (ROOT / cand / "__init__.py").is_file() and cut == len(parts):
                return str(cand / "__init__.py")
        return ".".join(parts)

    def visit(body) -> None:
        for node in body:
            if isinstance(node, ast.Import):
                found.update(target(a.name, 0) for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                if node.module is None:      # from . import x
                    found.update(target(a.name, node.level) for a in node.names)
                else:
                    found.add(target(node.module, node.level))
            elif isinstance(node, ast.If):
                if not (isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"):
                    visit(node.body)
                    visit(node.orelse)
            elif isinstance(node, ast.Try):
                visit(node.body)
                for h in node.handlers:
                    visit(h.body)
    visit(tree_.body)
    return found


def test_every_module_is_on_the_map_and_every_entry_exists():
    rows = map_rows()
    assert rows, f"no module map found in {MAP}"
    bad_layers = [(p, layer) for p, layer in rows if layer not in LAYERS]
    assert not bad_layers, f"layers must be one of {sorted(LAYERS)}: {bad_layers}"
    missing_entries = [p for paths, _ in rows for p in paths if not expand(p)]
    assert not missing_entries, f"the map lists files that do not exist: {missing_entries}"
    listed: dict[str, int] = {}
    for paths, _ in rows:
        for f in set().union(*(expand(p) for p in paths)):
            listed[f] = listed.get(f, 0) + 1
    unlisted = sorted(tree() - set(listed))
    assert not unlisted, f"modules missing from the map in docs/architecture.md: {unlisted}"
    twice = sorted(f for f, k in listed.items() if k > 1)
    assert not twice, f"listed in more than one row: {twice}"


def test_core_modules_import_nothing_of_ros_when_imported():
    layers = layer_of()
    wrong = {}
    for f, layer in sorted(layers.items()):
        if layer != "core" or not f.endswith(".py"):
            continue
        bad = sorted(m for m in module_imports(ROOT / f)
                     if m.startswith("rclpy") or m.startswith("rcl_") or layers.get(m) == "ros")
        if bad:
            wrong[f] = bad
    assert not wrong, f"core modules that import ros ones at import time (move the import or the module): {wrong}"


ROS_FREE_FOLDERS = ("artforms_ros/core/", "artforms_ros/studies/", "artforms_ros/bags/")


def test_the_ros_free_folders_hold_only_core_modules():
    """The folders are the layers: whatever the map calls *ros* lives in ros/, run/ or cli/."""
    layers = layer_of()
    wrong = sorted(f for f, layer in layers.items() if f.startswith(ROS_FREE_FOLDERS) and layer != "core")
    assert not wrong, f"modules of the ros layer inside a ROS-free folder (move them to artforms_ros/ros/): {wrong}"


def test_the_test_tree_mirrors_the_packages():
    """test/artforms_ros/<folder>/ for artforms_ros/<folder>/, test/servo_sim/ for servo_sim/; no test
    file for a folder that does not exist, and the basenames unique (pytest imports them by name)."""
    tests = sorted((ROOT / "test").rglob("test_*.py"))
    names = [p.name for p in tests]
    assert len(names) == len(set(names)), sorted({n for n in names if names.count(n) > 1})
    for p in tests:
        rel = p.relative_to(ROOT / "test")
        if len(rel.parts) == 1 or rel.parts[0] == "e2e":
            continue
        assert (ROOT / Path(*rel.parts[:-1])).is_dir(), f"{rel} mirrors no package folder"


#: modules that only declare (exception types, records, parameter tables): no test file of their own;
#: what uses them is tested. A module is allowed here only while it defines no function beyond
#: dunder methods and properties (checked below), so logic added to one needs its test file.
DECLARATIONS = ("artforms_ros/core/errors.py", "artforms_ros/bags/errors.py", "artforms_ros/bags/records.py")


def _declares_only(path: Path) -> bool:
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            dunder = node.name.startswith("__") and node.name.endswith("__")
            prop = any(isinstance(d, ast.Name) and d.id == "property" for d in node.decorator_list)
            if not (dunder or prop):
                return False
    return True


def test_every_module_with_logic_has_a_test_file_of_its_own_in_the_mirrored_folder():
    """test/<package path>/test_<module>.py (or test_<module>_<aspect>.py) for every module of the
    three packages; a node's parameter table (*_params.py declaring only) and DECLARATIONS are
    exempt, the latter only while they declare only."""
    tests = list((ROOT / "test").rglob("test_*.py"))
    missing, not_declaring = [], []
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            rel = f.relative_to(ROOT)
            if f.name.startswith("__"):
                continue
            if str(rel) in DECLARATIONS:
                if not _declares_only(f):
                    not_declaring.append(str(rel))
                continue
            if f.name.endswith("_params.py") and _declares_only(f):     # a node's parameter table
                continue
            folder = ROOT / "test" / rel.parent
            if not any(t.parent == folder and (t.name == f"test_{f.stem}.py" or t.name.startswith(f"test_{f.stem}_"))
                       for t in tests):
                missing.append(str(rel))
    assert not missing, f"modules without a test file of their own (test/<their folder>/test_<module>.py): {missing}"
    assert not not_declaring, f"exempt modules that define functions now (give them a test file): {not_declaring}"


def _kernels():
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            for node in ast.parse(f.read_text()).body:
                if isinstance(node, ast.FunctionDef) and any("jit" in ast.unparse(d) for d in node.decorator_list):
                    yield f.relative_to(ROOT), node


def test_every_kernel_documents_each_of_its_parameters():
    """A compiled kernel's docstring names every parameter it takes (the records' fields are
    documented where the records are defined)."""
    missing = {}
    for rel, node in _kernels():
        doc = ast.get_docstring(node) or ""
        names = [a.arg for a in node.args.args if not re.search(rf"\b{re.escape(a.arg)}\b", doc)]
        if names:
            missing[f"{rel}:{node.name}"] = names
    assert not missing, f"kernel parameters no docstring names: {missing}"


def test_the_import_resolver_sees_what_a_module_imports(tmp_path):
    # the checks above are only as good as this: a relative, an absolute and a guarded import
    found = module_imports(ROOT / "artforms_ros" / "run" / "processes.py")
    assert "artforms_ros/ros/dds.py" in found and "artforms_ros/ros/ros_params.py" in found
    found = module_imports(ROOT / "task_sim" / "task_params.py")
    assert "artforms_ros/core/contract.py" in found and "artforms_ros/core/params.py" in found


def all_imports(path: Path) -> set[str]:
    """Top-level package names a module imports anywhere (inside functions too)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_the_level_packages_talk_only_where_the_architecture_page_says():
    allowed_servo = {"artforms_ros/cli/main.py", "artforms_ros/studies/bench.py"}   # artforms servo-bench, the bench's servo row
    wrong = []
    for p in sorted((ROOT / "artforms_ros").rglob("*.py")):
        rel = str(p.relative_to(ROOT))
        used = all_imports(p)
        if "task_sim" in used:
            wrong.append(f"{rel} imports task_sim")
        if "servo_sim" in used and rel not in allowed_servo:
            wrong.append(f"{rel} imports servo_sim")
    for pkg, other in (("servo_sim", "task_sim"), ("task_sim", "servo_sim")):
        for p in sorted((ROOT / pkg).rglob("*.py")):
            if other in all_imports(p):
                wrong.append(f"{p.relative_to(ROOT)} imports {other}")
    assert not wrong, wrong
