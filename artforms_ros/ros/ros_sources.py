"""The rclpy side of :mod:`artforms_ros.ros.command_sources`: who may command the arm
(``command_sources``: :func:`command_gate`) and who may control a node (``control_sources``:
:class:`ControlGuard`), judged against the ROS graph.

A node builds one :class:`ControlGuard` from its ``control_sources`` parameter, then

* subscribes to its control topics through :meth:`ControlGuard.subscribe` (each message attributed
  by its publisher gid; one whose publisher the graph does not name yet is held, in order, until it
  does: :class:`~artforms_ros.ros.command_sources.HeldMessages`; the node calls :meth:`ControlGuard.poll`
  from a timer it already has),
* creates its control services through :meth:`ControlGuard.service` (a request is executed only
  while every client the graph lists for the service is a control source:
  :class:`~artforms_ros.ros.command_sources.ClientGate`), and
* calls :meth:`ControlGuard.guard_parameter_writes` once its parameters are declared
  (``set_parameters`` / ``set_parameters_atomically`` from anyone else are refused with the
  reason; reading parameters stays open; the node's own ``set_parameters`` calls are not service
  calls and are not judged).

Refusals are counted in ``counts['refused_control']`` (the node's diagnostics) and logged once per
source and input.
"""

from __future__ import annotations

import inspect
from typing import Any, Callable, MutableMapping

from artforms_ros.ros.command_sources import (ClientGate, HeldMessages, Publisher, RefusalBook, SourceGate, SourceVerdict, gid_text,
                              resolve_sources)

__all__ = ["message_gid", "command_gate", "ControlGuard", "REFUSED_CONTROL"]

#: the counts key (diagnostics) of refused control inputs
REFUSED_CONTROL = "refused_control"


def message_gid(info: Any) -> bytes | None:
    """The publisher's endpoint gid in a subscription's MessageInfo (rclpy >= 9.1: a dict
    ``{'implementation_identifier', 'data'}``; a plain byte sequence is taken too); None when this
    rclpy does not give it (Jazzy's 7.1)."""
    gid = info.get("publisher_gid") if isinstance(info, dict) else getattr(info, "publisher_gid", None)
    if isinstance(gid, dict):
        gid = gid.get("data")
    return None if gid is None else bytes(gid)


def _publishers(node: Any, topic_name: str, no_mangle: bool = False) -> Callable[[], list[Publisher]]:
    def lookup() -> list[Publisher]:
        return [Publisher(i.node_namespace, i.node_name, bytes(i.endpoint_gid))
                for i in node.get_publishers_info_by_topic(topic_name, no_mangle=no_mangle)]
    return lookup


def command_gate(node: Any, sources: Any, topic_name: str = "joint_command") -> SourceGate:
    """A :class:`~artforms_ros.ros.command_sources.SourceGate` for ``node``'s subscription to
    ``topic_name`` with the ``command_sources`` parameter value ``sources`` (names relative to
    the node's namespace); logs what it accepts (a WARN when it accepts every publisher)."""
    gate = SourceGate(resolve_sources(list(sources), node.get_namespace()),
                      _publishers(node, node.resolve_topic_name(topic_name)))
    if gate.accepts_any:
        node.get_logger().warning(f"command_sources {list(sources)!r}: {topic_name} from ANY publisher on this "
                                  "ROS_DOMAIN_ID is executed (set command_sources to the planner's node name)")
    else:
        node.get_logger().info(f"{topic_name} executed only from {gate.describe()} (command_sources)")
    return gate


def _refuse_trigger(request: Any, response: Any, reason: str) -> Any:
    response.success = False
    response.message = reason
    return response


def _refuse_set_parameters(request: Any, response: Any, reason: str) -> Any:
    from rcl_interfaces.msg import SetParametersResult

    response.results = [SetParametersResult(successful=False, reason=reason) for _ in request.parameters]
    return response


def _refuse_set_parameters_atomically(request: Any, response: Any, reason: str) -> Any:
    from rcl_interfaces.msg import SetParametersResult

    response.result = SetParametersResult(successful=False, reason=reason)
    return response


#: the parameter services that write, and how each says no
_PARAMETER_WRITES = {"set_parameters": _refuse_set_parameters,
                     "set_parameters_atomically": _refuse_set_parameters_atomically}


class ControlGuard:
    """``node``'s ``control_sources`` (see the module docstring). ``counts`` is the node's
    diagnostics counts (``refused_control`` is added)."""

    def __init__(self, node: Any, sources: Any, counts: MutableMapping[str, Any], *, hold_s: float = 2.0):
        self.node = node
        self.allowed = resolve_sources(list(sources), node.get_namespace(), param="control_sources")
        self.counts = counts
        self.counts.setdefault(REFUSED_CONTROL, 0)
        self.book = RefusalBook()
        self.hold_s = float(hold_s)
        self._held: list[HeldMessages] = []
        if self.allowed is None:
            node.get_logger().warning(f"control_sources {list(sources)!r}: targets, obstacles, service calls and "
                                      "parameter writes from ANYONE on this ROS_DOMAIN_ID are taken")
        else:
            node.get_logger().info(f"control inputs taken only from {self.describe()} (control_sources)")

    def describe(self) -> str:
        return "everyone" if self.allowed is None else ", ".join(sorted(self.allowed))

    def _refused(self, what: str, v: SourceVerdict) -> str:
        first = self.book.refuse(what, v.who)
        self.counts[REFUSED_CONTROL] = self.book.refused
        gid = f" (publisher gid {gid_text(v.gid)})" if v.gid is not None else ""
        reason = (f"{what} refused: it comes from {v.who}{gid}, {v.reason}; control_sources: {self.describe()} "
                  f"(a node parameter, read-only: restart the node to widen it)")
        if first:
            self.node.get_logger().warning(f"{reason} [{self.counts[REFUSED_CONTROL]} control inputs refused so far; "
                                           f"further ones from this source are counted, not logged]")
        return reason

    # -- topics ----------------------------------------------------------------------------------
    def subscribe(self, msg_type: Any, topic_name: str, callback: Callable[[Any], None], qos: Any) -> Any:
        """A subscription to control topic ``topic_name`` whose ``callback(msg)`` sees only the
        messages of control sources."""
        gate = SourceGate(self.allowed, _publishers(self.node, self.node.resolve_topic_name(topic_name)),
                          role="control source")
        held = HeldMessages(gate, callback, lambda v: self._refused(f"{topic_name} message", v), hold_s=self.hold_s)
        self._held.append(held)
        return self.node.create_subscription(msg_type, topic_name, lambda msg, info: held.offer(message_gid(info), msg),
                                             qos)

    def poll(self) -> None:
        """Decide the held messages whose publisher the graph now names (call from a timer)."""
        for h in self._held:
            if len(h):
                h.poll()

    @property
    def held(self) -> int:
        return sum(len(h) for h in self._held)

    # -- services --------------------------------------------------------------------------------
    def _client_gate(self, service_name: str) -> ClientGate:
        fq = self.node.resolve_service_name(service_name)
        return ClientGate(self.allowed, _publishers(self.node, f"rq{fq}Request", no_mangle=True))

    def _guarded(self, what: str, gate: ClientGate, callback: Callable, refuse: Callable) -> Callable:
        if self.allowed is None:
            return callback
        if inspect.iscoroutinefunction(callback):
            async def guarded_async(request: Any, response: Any) -> Any:
                v = gate.check()
                if not v.allowed:
                    return refuse(request, response, self._refused(what, v))
                return await callback(request, response)
            return guarded_async

        def guarded(request: Any, response: Any) -> Any:
            v = gate.check()
            if not v.allowed:
                return refuse(request, response, self._refused(what, v))
            return callback(request, response)
        return guarded

    def service(self, srv_type: Any, service_name: str, callback: Callable, **kwargs: Any) -> Any:
        """A std_srvs/Trigger service executed only for control sources (refused: success false,
        the reason in message)."""
        srv = self.node.create_service(srv_type, service_name, callback, **kwargs)
        srv.callback = self._guarded(f"{srv.service_name} call", self._client_gate(srv.service_name), callback,
                                     _refuse_trigger)
        return srv

    def guard_parameter_writes(self) -> None:
        """Parameter writes through the node's parameter services only from control sources."""
        own = self.node.get_fully_qualified_name()
        for srv in list(self.node.services):
            base, _, leaf = srv.service_name.rpartition("/")
            if leaf in _PARAMETER_WRITES and base == own:
                srv.callback = self._guarded(f"{srv.service_name} call", self._client_gate(srv.service_name),
                                             srv.callback, _PARAMETER_WRITES[leaf])
