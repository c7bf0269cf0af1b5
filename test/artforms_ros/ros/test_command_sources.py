"""command_sources and control_sources (ROS-free): resolving the parameters (names and globs),
attributing a message to its publisher by gid with a cached graph, the fallback when rclpy gives
no publisher gid, judging a service request by the service's clients, holding control messages
until their publisher is named, and logging refusals once per source."""

from __future__ import annotations

import pytest

from artforms_ros.ros.command_sources import (ANY_SOURCE, UNKNOWN_NODE_NAME, ClientGate, HeldMessages, Publisher,
                                          RefusalBook, SourceGate, gid_text, is_listed, resolve_sources)
from artforms_ros.core.contract import DEFAULT_COMMAND_SOURCES, DEFAULT_CONTROL_SOURCES
from artforms_ros.core.errors import ConfigError

PRIM = Publisher("/arm", "artforms_prim", b"\x01" * 16)
FORGER = Publisher("/arm", "forger", b"\x02" * 16)
ELSEWHERE = Publisher("/", "artforms_prim", b"\x03" * 16)   # PRIM's name in another namespace


class Graph:
    """A stand-in for the node's graph query: returns ``pubs``, counts the queries."""

    def __init__(self, *pubs: Publisher):
        self.pubs = list(pubs)
        self.queries = 0

    def __call__(self):
        self.queries += 1
        return list(self.pubs)


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def gate(graph, sources=DEFAULT_COMMAND_SOURCES, ns="/arm", clock=None, **kw):
    return SourceGate(resolve_sources(list(sources), ns), graph, clock=clock or Clock(), **kw)


def test_resolve_sources_relative_absolute_any_and_bad_names():
    assert resolve_sources(["artforms_prim", "/tools/x"], "/arm") == {"/arm/artforms_prim", "/tools/x"}
    assert resolve_sources(["artforms_prim"], "/") == {"/artforms_prim"}
    assert resolve_sources(["artforms_prim"], "") == {"/artforms_prim"}
    assert resolve_sources(["a"], "/x/y/") == {"/x/y/a"}
    assert resolve_sources([], "/arm") is None and resolve_sources(["artforms_prim", ANY_SOURCE], "/arm") is None
    for bad in ("", "prim/", "a b", "pr*m", "~/x", "a//b"):
        with pytest.raises(ConfigError, match="command_sources"):
            resolve_sources([bad], "/arm")


def test_known_publishers_are_cached_and_only_sources_allowed():
    g = Graph(PRIM, FORGER, ELSEWHERE)
    sg = gate(g)
    for _ in range(1000):
        assert sg.check(PRIM.gid).allowed
    v = sg.check(FORGER.gid)
    assert not v.allowed and v.who == "/arm/forger" and v.gid == FORGER.gid and "not a command source" in v.reason
    assert not sg.check(ELSEWHERE.gid).allowed                 # the name alone is not enough: namespace too
    assert g.queries == 1                                      # one graph query for 1002 messages
    text = sg.refusal(v, "joint_command refused", 3)
    assert "/arm/forger" in text and gid_text(FORGER.gid) in text and "/arm/artforms_prim" in text and "[3 " in text


def test_a_new_publisher_triggers_one_query_an_unnamed_one_is_refused_and_retried():
    clock = Clock()
    g = Graph(FORGER)
    sg = gate(g, clock=clock, retry_s=0.05)
    assert not sg.check(FORGER.gid).allowed and g.queries == 1
    # PRIM not in the graph yet, then listed without its node name: refused, looked up again at most every retry_s
    for _ in range(100):
        assert not sg.check(PRIM.gid).allowed
    assert g.queries == 2
    g.pubs.append(Publisher("/arm", UNKNOWN_NODE_NAME, PRIM.gid))
    clock.t = 0.06
    v = sg.check(PRIM.gid)
    assert not v.allowed and "not known" in v.reason and g.queries == 3
    g.pubs[-1] = PRIM
    assert not sg.check(PRIM.gid).allowed and g.queries == 3   # within retry_s: not asked again
    clock.t = 0.12
    assert sg.check(PRIM.gid).allowed and g.queries == 4
    assert sg.check(PRIM.gid).allowed and g.queries == 4


def test_cache_is_bounded_under_publisher_churn():
    g = Graph(PRIM)
    sg = gate(g, max_cache=20)
    for i in range(500):                                       # 500 short-lived foreign publishers
        pub = Publisher("/arm", f"n{i}", i.to_bytes(16, "big"))
        g.pubs[1:] = [pub]
        assert not sg.check(pub.gid).allowed
        assert len(sg._known) + len(sg._unknown) <= 20 + 2
    assert sg.check(PRIM.gid).allowed


def test_any_accepts_everything_without_queries():
    g = Graph(FORGER)
    sg = gate(g, sources=[ANY_SOURCE])
    assert sg.accepts_any and sg.check(FORGER.gid).allowed and sg.check(None).allowed and g.queries == 0


def test_without_a_gid_every_publisher_must_be_a_source():
    g = Graph(PRIM, Publisher("/arm", "artforms_check_driver", b"\x04" * 16))
    sg = gate(g)
    assert sg.check(None).allowed
    g.pubs.append(FORGER)
    v = sg.check(None)
    assert not v.allowed and "/arm/forger" in v.reason and v.gid is None
    g.pubs[-1] = Publisher("/arm", UNKNOWN_NODE_NAME, b"\x05" * 16)   # an endpoint not yet named: refused too
    assert not sg.check(None).allowed
    g.pubs.pop()
    assert sg.check(None).allowed


TASK = Publisher("/arm", "task_sim", b"\x04" * 16)
TOOL = Publisher("/arm", "artforms_tool", b"\x05" * 16)
ROS2CLI = Publisher("/", "_ros2cli_4242", b"\x06" * 16)
UNNAMED = Publisher("/arm", UNKNOWN_NODE_NAME, b"\x07" * 16)


def test_globs_must_be_absolute_and_match_fully_qualified_names():
    allowed = resolve_sources(["task_sim", "/_ros2cli_*"], "/arm", param="control_sources")
    assert allowed == {"/arm/task_sim", "/_ros2cli_*"}
    assert is_listed(allowed, "/_ros2cli_4242") and is_listed(allowed, "/arm/task_sim")
    assert not is_listed(allowed, "/arm/_ros2cli_1") and not is_listed(allowed, "/arm/forger")
    assert is_listed(None, "/anyone")
    with pytest.raises(ConfigError, match="control_sources"):
        resolve_sources(["_ros2cli_*"], "/arm", param="control_sources")      # relative glob: ambiguous


def test_a_service_request_runs_only_while_every_listed_client_is_a_control_source():
    allowed = resolve_sources(list(DEFAULT_CONTROL_SOURCES), "/arm", param="control_sources")
    g = Graph()
    cg = ClientGate(allowed, g)
    v = cg.check()
    assert not v.allowed and "not known" in v.reason                       # nobody listed: the caller left
    g.pubs = [TOOL]
    assert cg.check().allowed
    g.pubs = [TOOL, TASK]
    assert cg.check().allowed
    g.pubs = [TOOL, FORGER]                                                  # a foreign client blocks everyone
    v = cg.check()
    assert not v.allowed and v.who == "/arm/forger" and "not a control source" in v.reason
    g.pubs = [UNNAMED]
    assert not cg.check().allowed
    g.pubs = [FORGER]
    assert ClientGate(None, g).check().allowed                               # '*': everyone


def test_control_messages_wait_for_their_publisher_to_be_named_and_keep_their_order():
    clock = Clock()
    g = Graph(TASK)
    sg = SourceGate(resolve_sources(list(DEFAULT_CONTROL_SOURCES), "/arm"), g, clock=clock, role="control source")
    taken, refused = [], []
    held = HeldMessages(sg, taken.append, refused.append, hold_s=2.0)
    held.offer(TASK.gid, "t1")
    assert taken == ["t1"] and not len(held)
    late = Publisher("/arm", "task_sim", b"\x08" * 16)                     # TASK's second publisher, not named yet
    g.pubs = [TASK, Publisher("/arm", UNKNOWN_NODE_NAME, late.gid)]
    held.offer(late.gid, "o1")
    held.offer(TASK.gid, "t2")                                               # behind o1: order kept
    assert taken == ["t1"] and len(held) == 2 and not refused
    clock.t = 0.5
    held.poll()
    assert taken == ["t1"] and len(held) == 2
    g.pubs = [TASK, late]                                                    # the graph names it
    clock.t = 0.6
    held.poll()
    assert taken == ["t1", "o1", "t2"] and not len(held) and not refused
    g.pubs.append(FORGER)
    held.offer(FORGER.gid, "f1")                                              # a named foreigner: refused at once
    assert refused and refused[-1].who == "/arm/forger" and "not a control source" in refused[-1].reason
    ghost = b"\x09" * 16                                                    # never named: refused after hold_s
    held.offer(ghost, "g1")
    clock.t = 2.5
    held.poll()
    assert len(held) == 1
    clock.t = 2.7
    held.poll()
    assert not len(held) and refused[-1].gid == ghost and taken == ["t1", "o1", "t2"]


def test_refusals_are_logged_once_per_source_and_input_and_all_counted():
    book = RefusalBook()
    assert book.refuse("target", "/arm/forger")
    assert not any(book.refuse("target", "/arm/forger") for _ in range(999))
    assert book.refuse("clear_memory", "/arm/forger") and book.refuse("target", "/arm/other")
    assert book.refused == 1002 and book.by_input == {"target": 1001, "clear_memory": 1}
