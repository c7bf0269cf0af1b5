"""``artforms call`` and ``artforms param``: call a node's service or read / write its parameters
as the node ``artforms_tool`` -- a control source of every node by default (``control_sources``,
artforms_ros/ros/command_sources.py), where ``ros2 service call`` / ``ros2 param set`` (a node named
``_ros2cli_<pid>``) are not.

    artforms call SERVICE [--node artforms_prim] [--namespace NS] [--domain-id D] [--timeout S]
        SERVICE: save_memory | clear_memory | go_home | go_segment_start (std_srvs/Trigger of PRIM,
        or of --node). Prints the reply; exit 0 when it says success, 1 when it refuses, 2 when no
        such service answers.

    artforms param NODE NAME [VALUE] [--namespace NS] [--domain-id D] [--timeout S]
        Without VALUE: print the parameter. With VALUE (YAML, as ``ros2 param set`` takes it: 0.3,
        true, "[a, b]"): set it and print the node's verdict; exit 0 when taken, 1 when refused.

A control source is judged by the node's view of the ROS graph, which names a new client's node
a moment after the client exists; a refusal that says the caller is not known yet is retried
for up to 2 s. A request without a reply is sent again every 2 s (a reply sent before the server
has matched this client's reply reader is lost) until ``--timeout``.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from artforms_ros.core.contract import PRIM_NODE_NAME, TOOL_NODE_NAME

__all__ = ["call_service", "get_parameter", "set_parameter", "register"]

#: PRIM's Trigger services
PRIM_SERVICES = ("save_memory", "clear_memory", "go_home", "go_segment_start")
#: a refusal that may pass once the graph names this tool's client (command_sources.ClientGate)
_NOT_KNOWN_YET = "not known"
_RETRY_S = 2.0
#: a request without a reply is sent again after this long
_RESEND_S = 2.0


class ToolError(RuntimeError):
    """The node or its service did not answer (exit 2)."""


def _node(ctx: Any, namespace: str) -> Any:
    from rclpy.node import Node

    return Node(TOOL_NODE_NAME, namespace=namespace or "", context=ctx, start_parameter_services=False)


def _target(node_name: str, namespace: str) -> str:
    if node_name.startswith("/"):
        return node_name
    ns = namespace.strip("/")
    return f"/{ns}/{node_name}" if ns else f"/{node_name}"


def _spin_until(ex: Any, cond: Any, timeout: float) -> bool:
    """Spin ``ex`` until ``cond()`` holds or ``timeout`` s passed; returns ``cond()``."""
    end = time.monotonic() + timeout
    while not cond() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    return bool(cond())


def _ask(ex: Any, send: Any, timeout: float, what: str) -> Any:
    """The reply to ``send()`` (a Future), sent again every _RESEND_S without one: a service can be
    ready for this client before the server has matched the client's reply reader, and that first
    reply is lost. Every request of these tools may be repeated (saves, moves home, clears, sets).
    ToolError when nothing answers within ``timeout``."""
    end = time.monotonic() + timeout
    while True:
        left = end - time.monotonic()
        fut = send()
        if _spin_until(ex, fut.done, min(_RESEND_S, max(0.0, left))):
            return fut.result()
        if time.monotonic() >= end:
            raise ToolError(f"{what}: no answer within {timeout} s")


def _until_known(ex: Any, send: Any, outcome: Any) -> tuple[bool, str]:
    """``outcome(send())`` = (taken, reason), sent again while the node refuses because the graph
    does not name this tool's client yet (for up to _RETRY_S)."""
    retry_until = time.monotonic() + _RETRY_S
    while True:
        ok, why = outcome(send())
        if ok or _NOT_KNOWN_YET not in why or time.monotonic() > retry_until:
            return ok, why
        ex.spin_once(timeout_sec=0.2)


def _with_node(namespace: str, domain_id: int | None, fn: Any) -> Any:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    try:
        node = _node(ctx, namespace)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        try:
            return fn(node, ex)
        finally:
            ex.shutdown(timeout_sec=1.0)
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def call_service(service: str, *, node_name: str = PRIM_NODE_NAME, namespace: str = "",
                 domain_id: int | None = None, timeout: float = 10.0) -> tuple[bool, str]:
    """Call the Trigger service ``service`` of ``node_name``: (success, message). ToolError when
    nothing answers."""
    from std_srvs.srv import Trigger

    name = f"{_target(node_name, namespace)}/{service}"

    def go(node: Any, ex: Any) -> tuple[bool, str]:
        cli = node.create_client(Trigger, name)
        if not _spin_until(ex, cli.service_is_ready, timeout):
            raise ToolError(f"no service {name} answers within {timeout} s (is the run up, on this ROS_DOMAIN_ID "
                            f"and namespace?)")
        return _until_known(ex, lambda: _ask(ex, lambda: cli.call_async(Trigger.Request()), timeout, name),
                            lambda r: (bool(r.success), str(r.message)))
    return _with_node(namespace, domain_id, go)


def _parameter_client(node: Any, ex: Any, target: str, timeout: float) -> Any:
    """A parameter client of ``target`` whose services answer (ToolError when they do not)."""
    from rclpy.parameter_client import AsyncParameterClient

    pc = AsyncParameterClient(node, target)
    if not _spin_until(ex, pc.services_are_ready, timeout):
        raise ToolError(f"node {target} does not answer parameter requests within {timeout} s")
    return pc


def get_parameter(node_name: str, name: str, *, namespace: str = "", domain_id: int | None = None,
                  timeout: float = 10.0) -> Any:
    """The value of parameter ``name`` of ``node_name``. ToolError when it does not answer or has
    no such parameter."""
    from rclpy.parameter import parameter_value_to_python

    target = _target(node_name, namespace)

    def go(node: Any, ex: Any) -> Any:
        pc = _parameter_client(node, ex, target, timeout)
        r = _ask(ex, lambda: pc.get_parameters([name]), timeout, f"{target} get_parameters")
        if not r.values or r.values[0].type == 0:
            raise ToolError(f"node {target} has no parameter {name!r}")
        return parameter_value_to_python(r.values[0])
    return _with_node(namespace, domain_id, go)


def set_parameter(node_name: str, name: str, value: Any, *, namespace: str = "", domain_id: int | None = None,
                  timeout: float = 10.0) -> tuple[bool, str]:
    """Set parameter ``name`` of ``node_name`` to ``value``: (taken, the node's reason)."""
    from rclpy.parameter import Parameter

    target = _target(node_name, namespace)

    def go(node: Any, ex: Any) -> tuple[bool, str]:
        pc = _parameter_client(node, ex, target, timeout)
        return _until_known(ex, lambda: _ask(ex, lambda: pc.set_parameters([Parameter(name, value=value)]), timeout,
                                             f"{target} set_parameters"),
                            lambda r: (bool(r.results[0].successful), str(r.results[0].reason)))
    return _with_node(namespace, domain_id, go)


def _yaml_value(text: str) -> Any:
    import yaml

    v = yaml.safe_load(text)
    if isinstance(v, list) and v and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v) and \
            any(isinstance(x, float) for x in v):
        v = [float(x) for x in v]      # a ROS double array cannot mix ints and floats
    return v


def _cmd_call(a: argparse.Namespace) -> int:
    try:
        ok, msg = call_service(a.service, node_name=a.node, namespace=a.namespace, domain_id=a.domain_id,
                               timeout=a.timeout)
    except ToolError as e:
        print(f"artforms call: {e}", file=sys.stderr)
        return 2
    print(f"{'success' if ok else 'refused'}: {msg}")
    return 0 if ok else 1


def _cmd_param(a: argparse.Namespace) -> int:
    try:
        if a.value is None:
            print(get_parameter(a.node, a.name, namespace=a.namespace, domain_id=a.domain_id, timeout=a.timeout))
            return 0
        ok, why = set_parameter(a.node, a.name, _yaml_value(a.value), namespace=a.namespace,
                                domain_id=a.domain_id, timeout=a.timeout)
    except ToolError as e:
        print(f"artforms param: {e}", file=sys.stderr)
        return 2
    print(f"set {a.name}" if ok else f"refused: {why}")
    return 0 if ok else 1


def _where(p: Any, timeout_help: str) -> None:
    """The options both tools share: where the node is and how long to wait for it."""
    p.add_argument("--namespace", default="", help="the run's namespace (default: none)")
    p.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: the environment's)")
    p.add_argument("--timeout", type=float, default=10.0, help=timeout_help)


def register(sub: Any) -> None:
    c = sub.add_parser("call", help="call a PRIM service (save_memory, clear_memory, go_home, go_segment_start) "
                                    "as artforms_tool, a control source by default")
    c.add_argument("service", help=f"one of {', '.join(PRIM_SERVICES)} (a Trigger service of --node)")
    c.add_argument("--node", default=PRIM_NODE_NAME, help="the node offering it (default PRIM)")
    _where(c, "seconds to wait for the service and its reply")
    c.set_defaults(fn=_cmd_call)
    p = sub.add_parser("param", help="read or set a node's parameter as artforms_tool, a control source by default")
    p.add_argument("node", help="the node (artforms_prim, servo_sim, task_sim, ...), relative to --namespace")
    p.add_argument("name", help="the parameter")
    p.add_argument("value", nargs="?", default=None, help="new value, as YAML; omitted: print the value")
    _where(p, "seconds to wait for the node and its reply")
    p.set_defaults(fn=_cmd_param)
