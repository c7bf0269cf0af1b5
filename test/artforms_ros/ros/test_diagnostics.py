"""ros.diagnostics: the contract's statuses built and read back as typed records (node, kind,
state, seq, numbers), the array stamped with the node's fully qualified name as hardware_id."""

import math

from ros_testing import NodeHarness

from artforms_ros.core.contract import KEY_SEQ, KEY_STATE, SegmentState, StatusKind, status_name
from artforms_ros.ros.diagnostics import diag_array, diag_status, read_statuses


def test_a_status_reads_back_as_it_was_built(ros_context, tmp_path):
    with NodeHarness(ros_context, tmp_path) as h:
        node = h.probe
        a = diag_array(node, [diag_status(status_name("artforms_prim", StatusKind.TARGET),
                                          {KEY_STATE: SegmentState.ACCEPTED.value, KEY_SEQ: 7, "gain": 0.123456789},
                                          level=1, message="taken"),
                              diag_status("no colon here", {}, hardware_id="/else/where")])
        s, odd = read_statuses(a)
    assert (s.node, s.kind, s.level, s.message) == ("artforms_prim", "target", 1, "taken")
    assert s.state == "accepted" and s.seq == 7.0 and s.number("gain") == 0.123457     # floats as %.6g
    assert s.hardware_id == "/probe" and math.isnan(s.number("missing")) and s.number("missing", -1.0) == -1.0
    assert odd.hardware_id == "/else/where" and odd.state == "" and odd.seq == 0.0
