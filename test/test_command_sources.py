"""command_sources (ROS-free): resolving the parameter, attributing a message to its publisher by
gid with a cached graph, and the fallback when rclpy gives no publisher gid."""

from __future__ import annotations

import pytest

from artforms_ros.command_sources import (ANY_SOURCE, UNKNOWN_NODE_NAME, Publisher, SourceGate, gid_text,
                                          resolve_sources)
from artforms_ros.contract import DEFAULT_COMMAND_SOURCES
from artforms_ros.errors import ConfigError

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
