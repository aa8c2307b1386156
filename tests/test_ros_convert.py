"""chaski_core.protocol <-> chaski_msgs_py round trips over every message type, through the DDS wire format."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("rclpy")
pytest.importorskip("chaski_msgs_py.msg")

from hypothesis import given
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message

from chaski_core import protocol as p
from chaski_ros.convert import PROTOCOL_VERSION, ROS_TYPES, BadMessage, classify, from_ros, to_ros

# ROS strings are UTF-8 C strings: no surrogates, no NUL
names = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=12)
times = st.floats(allow_nan=False, allow_infinity=False)
seqs = st.integers(0, 2**64 - 1)


@st.composite
def claims(draw: st.DrawFn) -> p.Claim:
    events = draw(st.lists(names, min_size=1, max_size=5))
    performers = draw(st.lists(names, min_size=len(events), max_size=len(events)))
    return p.Claim(
        draw(names),
        draw(names),
        draw(seqs),
        draw(times),
        tuple(events),
        tuple(performers),
        draw(st.integers(-(2**63), 2**63 - 1)),
    )


messages = st.one_of(
    claims(),
    st.builds(p.Execution, names, names, names, times, names),
    st.builds(p.Ready, names, names, names, times),
    st.builds(p.Heartbeat, names, names, times),
    st.builds(p.LossClaim, names, names, seqs, times, names),
)


@given(messages)
def test_round_trip_through_the_wire(msg: p.Message) -> None:
    ros = to_ros(msg)
    assert ros.protocol_version == PROTOCOL_VERSION
    wire = serialize_message(ros)
    back = from_ros(deserialize_message(wire, type(ros)))
    assert back == msg and type(back) is type(msg)


def test_every_protocol_message_has_a_ros_type() -> None:
    assert set(ROS_TYPES) == set(p.Message.__args__)  # type: ignore[attr-defined]


@given(messages, st.sampled_from([math.nan, math.inf, -math.inf]))
def test_non_finite_time_is_bad_time(msg: p.Message, t: float) -> None:
    ros = to_ros(msg)
    ros.time = t
    with pytest.raises(BadMessage) as err:
        from_ros(ros)
    assert err.value.kind == "bad_time"


@given(messages, st.integers(0, 2**16 - 1).filter(lambda v: v != PROTOCOL_VERSION))
def test_other_protocol_version_is_malformed(msg: p.Message, version: int) -> None:
    ros = to_ros(msg)
    ros.protocol_version = version
    with pytest.raises(BadMessage) as err:
        from_ros(ros)
    assert err.value.kind == "malformed"


def test_claim_with_mismatched_performers_is_malformed() -> None:
    ros = to_ros(p.Claim("left", "h", 1, 2.0, ("a", "b"), ("left", "right")))
    ros.performers = ["left"]
    with pytest.raises(BadMessage, match="malformed"):
        from_ros(ros)
    ros.events, ros.performers = [], []
    with pytest.raises(BadMessage, match="malformed"):
        from_ros(ros)


def test_classify_against_the_plan() -> None:
    agents, events = frozenset({"left", "right"}), frozenset({"s", "a", "b"})

    def kind(msg: p.Message) -> str | None:
        return classify(msg, "H", agents, events)

    assert kind(p.Claim("left", "H", 1, 1.0, ("a",), ("left",))) is None
    assert kind(p.Claim("left", "G", 1, 1.0, ("a",), ("left",))) == "foreign_hash"
    assert kind(p.Claim("mallory", "H", 1, 1.0, ("a",), ("left",))) == "unknown_sender"
    assert kind(p.Claim("left", "H", 1, 1.0, ("zz",), ("left",))) == "unknown_event"
    assert kind(p.Claim("left", "H", 1, 1.0, ("a",), ("mallory",))) == "unknown_sender"
    assert kind(p.Execution("right", "H", "b", 1.0, "left")) is None
    assert kind(p.Execution("right", "H", "q", 1.0, "left")) == "unknown_event"
    assert kind(p.Ready("right", "H", "nope", 1.0)) == "unknown_event"
    assert kind(p.Heartbeat("right", "H", 1.0)) is None
    assert kind(p.LossClaim("right", "H", 1, 1.0, "ghost")) == "unknown_sender"
