"""The parameter-spec type (artforms_ros/core/params.py) without ROS: a spec is checked when it is made,
its value check, the run-time set read off the specs, and the tables built from it."""

from __future__ import annotations

import subprocess
import sys

import pytest

from artforms_ros.core.config import SCHEMA, SCHEMA_BY_NAME, parameters_markdown
from artforms_ros.core.errors import ConfigError
from artforms_ros.core.params import Change, ParamSpec, coerce, describe_line, markdown_rows, runtime_names, spec_table


@pytest.mark.parametrize("kwargs, what", [
    (dict(name="x", default=1, kind="integer", description="d"), "kind"),
    (dict(name="x", default=1.0, kind="float", description="d", low=2.0, high=1.0), "above high"),
    (dict(name="x", default="a", kind="str", description="d", low=0.0), "range applies to numbers"),
    (dict(name="x", default=5.0, kind="float", description="d", low=0.0, high=1.0), "default"),
    (dict(name="x", default="c", kind="str", description="d", choices=("a", "b")), "default"),
    (dict(name="x", default=[1.0], kind="float_list", description="d", low=2.0), "default"),
    (dict(name="x", default=1, kind="int", description="d", length="n"), "length"),
    (dict(name="x", default=[1.0], kind="float_list", description="d", length="2n"), "length"),
    (dict(name="x", default=1, kind="int", description="d", choices=[1, 2]), "tuple"),
    (dict(name="x", default=1, kind="int", description=""), "description"),
    (dict(name="bad name", default=1, kind="int", description="d"), "name"),
    (dict(name="x", default=1, kind="int", description="d", change="runtime"), "Change"),
    (dict(name="x", default=True, kind="int", description="d"), "integer"),
    (dict(name="x", default=["a", 1], kind="str_list", description="d"), "strings"),
])
def test_a_wrong_spec_fails_when_it_is_made_naming_it(kwargs, what):
    with pytest.raises(ConfigError, match="parameter spec 'x'|parameter spec 'bad name'") as e:
        ParamSpec(**kwargs)
    assert what in str(e.value)


def test_a_name_given_twice_in_one_table_is_refused():
    a = ParamSpec("a", 1, "int", "first")
    with pytest.raises(ConfigError, match="'a' is specified twice"):
        spec_table((a, ParamSpec("b", 1, "int", "b")), (ParamSpec("a", 2, "int", "again"),))


def test_coerce_checks_every_kind_against_its_spec():
    f = ParamSpec("f", 1.0, "float", "f", "s", 0.0, 10.0)
    assert coerce(f, 2) == 2.0 and isinstance(coerce(f, 2), float)
    for bad, msg in ((11.0, "out of range"), (float("nan"), "finite"), (True, "number"), ("1", "number")):
        with pytest.raises(ConfigError, match=msg):
            coerce(f, bad)
    i = ParamSpec("i", 1, "int", "i", "", 0, 5)
    assert coerce(i, 3.0) == 3
    with pytest.raises(ConfigError, match="integer"):
        coerce(i, 2.5)
    s = ParamSpec("s", ["a"], "str_list", "names")
    assert coerce(s, ("a", "b")) == ["a", "b"]
    with pytest.raises(ConfigError, match="list of strings"):
        coerce(s, ["a", 2])
    c = ParamSpec("c", "x", "str", "c", choices=("x", "y"))
    with pytest.raises(ConfigError, match="not one of"):
        coerce(c, "z")
    pts = ParamSpec("p", [[0.0, 1.0]], "point_list", "points")
    assert coerce(pts, [(1, 2)]) == [[1.0, 2.0]]
    with pytest.raises(ConfigError, match="non-empty"):
        coerce(pts, [])


def test_the_run_time_set_is_read_off_the_change_flag():
    specs = (ParamSpec("a", 1, "int", "a", change=Change.RUNTIME), ParamSpec("b", 1, "int", "b"),
             ParamSpec("c", 1, "int", "c", change=Change.READ_ONLY))
    assert runtime_names(specs) == {"a"}
    assert [p.runtime_changeable for p in specs] == [True, False, False]
    assert [p.read_only for p in specs] == [False, False, True]
    # the schema: what PRIM may take at run time is exactly what the schema marks RUNTIME
    assert runtime_names(SCHEMA) == {p.name for p in SCHEMA if p.change is Change.RUNTIME}
    assert {"eta", "acura", "kv"} <= runtime_names(SCHEMA)
    assert not runtime_names(SCHEMA) & {"memsize", "num_joints", "targets", "seed"}


def test_every_schema_default_passes_its_own_check_and_the_docs_show_the_flag():
    for p in SCHEMA:
        assert coerce(p, p.default) == p.default or p.kind == "float", p.name
    rows = {r.split("|")[1].strip(" `"): r for r in markdown_rows(SCHEMA, arm_ini=True)}
    assert "| read-only |" in rows["memsize"] and "| changeable |" in rows["eta"]
    assert "| changeable |" not in rows["home_posture_deg"] and "| read-only |" not in rows["home_posture_deg"]
    assert "(read-only)" in describe_line(SCHEMA_BY_NAME["memsize"])
    assert "(changeable at run time)" in describe_line(SCHEMA_BY_NAME["eta"])
    assert any("ARM.INI" in line for line in parameters_markdown())


def test_the_spec_modules_need_no_ros():
    code = ("import sys; import artforms_ros.core.params, artforms_ros.core.config, artforms_ros.ros.hand, artforms_ros.core.joint_map; "
            "from artforms_ros.ros.ros_params import node_tables, node_parameters_markdown; "
            "assert len(node_tables()) == 7 and list(node_parameters_markdown()); "
            "bad = [m for m in sys.modules if m.startswith(('rclpy', 'rcl_interfaces'))]; "
            "assert not bad, bad; print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "ok", out.stderr


def test_every_node_executable_has_its_table_in_the_docs():
    """A new node (console script) whose table is missing from ros_params.NODE_TABLES would be
    left out of `artforms params` and docs/parameters.md; each table sits beside its node."""
    import importlib
    import re
    from pathlib import Path

    from artforms_ros.ros.ros_params import FOXGLOVE_TABLE, NODE_TABLES, RECORDER_TABLE

    setup = (Path(__file__).resolve().parents[3] / "setup.py").read_text()
    scripts = dict(re.findall(r'"(\w+) = ([\w.]+):main"', setup))
    scripts.pop("artforms")   # the command line tool, not a node
    tables = {**NODE_TABLES, RECORDER_TABLE[0]: RECORDER_TABLE[1], FOXGLOVE_TABLE[0]: FOXGLOVE_TABLE[1]}
    assert {k: v.removesuffix("_node") + "_params" for k, v in scripts.items()} == tables
    for console, mod in tables.items():
        table = importlib.import_module(mod)
        assert all(isinstance(p, ParamSpec) for p in table.PARAMS)
        assert table.NODE_NAME == console or console in (RECORDER_TABLE[0], FOXGLOVE_TABLE[0])
