"""cli.ros_tools: `artforms call` / `artforms param` against running nodes, as a control source."""

from __future__ import annotations

from hierarchy_testing import Harness  # noqa: F401  (the ``ros`` fixture's harness)

from artforms_ros.core.contract import DEFAULT_CONTROL_SOURCES  # noqa: E402


def test_artforms_call_and_param_act_as_a_control_source(ros, ros_domain):
    """`artforms call` / `artforms param` (node artforms_tool, another rclpy Context in a thread)
    save PRIM's memory, set and read its parameter under the default control_sources; a refused
    call reports the reason (here: a foreign client on the service)."""
    import threading

    from rclpy.node import Node
    from std_srvs.srv import Trigger

    from artforms_ros.cli.ros_tools import call_service, get_parameter, set_parameter

    prim = ros.prim(control_sources=list(DEFAULT_CONTROL_SOURCES))
    got: dict = {}

    def tools():
        try:
            got["save"] = call_service("save_memory", domain_id=ros_domain)
            got["set"] = set_parameter("artforms_prim", "step_timeout", 0.4, domain_id=ros_domain)
            got["get"] = get_parameter("artforms_prim", "step_timeout", domain_id=ros_domain)
            got["bad"] = set_parameter("artforms_prim", "step_timeout", -1.0, domain_id=ros_domain)
        except Exception as e:          # shown by the assertion below
            got["error"] = repr(e)

    th = threading.Thread(target=tools)
    th.start()
    assert ros.spin_until(lambda: not th.is_alive(), 90.0)
    th.join()
    assert "error" not in got, got
    assert got["save"][0] and prim.memory_path.is_file(), got["save"]
    assert got["set"] == (True, "") and prim.p["step_timeout"] == 0.4 and got["get"] == 0.4, got
    assert not got["bad"][0] and "step_timeout" in got["bad"][1], got["bad"]       # the node's own check
    forger = ros.add(Node("forger", context=ros.ctx))
    forger.create_client(Trigger, "artforms_prim/clear_memory")
    assert ros.spin_until(lambda: any(n == "forger" for n, _ in
                                      [(i.node_name, 0) for i in prim.get_publishers_info_by_topic(
                                          "rq/artforms_prim/clear_memoryRequest", no_mangle=True)]), 5.0)
    th = threading.Thread(target=lambda: got.update(clear=call_service("clear_memory", domain_id=ros_domain)))
    th.start()
    assert ros.spin_until(lambda: not th.is_alive(), 60.0)
    th.join()
    assert not got["clear"][0] and "/forger" in got["clear"][1], got["clear"]
