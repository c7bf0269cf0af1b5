"""scripts/fault_campaign.py's command line: the forger's own call must parse (it once exited at
argparse, unseen, and every campaign ran without a forger). The campaigns themselves take minutes
(their figures are in the README)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "fault_campaign.py"


def _script():
    spec = importlib.util.spec_from_file_location("fault_campaign", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_forger_call_and_kinds_parse_unknown_kind_refused():
    fc = _script()
    for kind in fc.KINDS[1:]:
        a = fc.parse_args(["--forger", kind])
        assert a.forger == kind and a.kinds == []
    a = fc.parse_args(["--segments", "20", "--command-sources", "*", "forged_cmd", "clean"])
    assert a.kinds == ["forged_cmd", "clean"] and a.segments == 20 and a.command_sources == "*"
    assert fc.parse_args([]).kinds == []                       # all kinds
    with pytest.raises(SystemExit):
        fc.parse_args(["bogus"])
