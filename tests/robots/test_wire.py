"""JSON read off a topic is bounded (size, depth), strict (no duplicate keys, no NaN) and never
raises anything but ValueError; a guarded callback never lets an exception reach its executor."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navguard.robots.wire import CallbackErrors, guarded, json_depth_exceeds, read_json_object


@pytest.mark.parametrize("text,why", [
    ("[" * 100_000, "nested deeper"), ("{" * 40 + "}" * 40, "nested deeper"), ("x" * 5000, "characters"),
    ('{"a": 1, "a": 2}', "duplicate key 'a'"), ('{"a": NaN}', "NaN"), ('{"a": -Infinity}', "Infinity"),
    ("[1, 2]", "JSON object"), ("not json", "Expecting value"), ('{"s": "\\ud800"', "Unterminated|Expecting"),
])
def test_bad_messages_are_refused_with_a_reason(text, why):
    with pytest.raises(ValueError, match=why):  # a ValueError, never a RecursionError: depth is checked first
        read_json_object(text, max_chars=4096 if len(text) <= 5000 else 200_000)


def test_brackets_inside_strings_do_not_count():
    text = json.dumps({"note": "[" * 1000 + "{" * 1000, "n": [[[1]]]})
    assert not json_depth_exceeds(text, 4)
    assert read_json_object(text, max_chars=10_000)["n"] == [[[1]]]


JSON = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=5),
                    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=4), kids, max_size=4),
                    max_leaves=30)


@settings(max_examples=300, deadline=None)
@given(text=st.one_of(st.text(max_size=300), JSON.map(json.dumps), st.text(alphabet="[]{}\",:1\\", max_size=300)))
def test_any_text_gives_an_object_or_a_value_error(text):
    try:
        value = read_json_object(text, max_chars=4096, max_depth=8)
    except ValueError:
        return
    assert isinstance(value, dict) and value == json.loads(text)


def test_a_guarded_callback_never_raises():
    errors = CallbackErrors()

    def bad(msg):
        raise RecursionError("deep")

    guarded(bad, "scene", errors)("x")
    guarded(lambda m: m["missing"], "scene", errors)({})
    assert errors.counts == {"scene": 2} and "RecursionError: deep" in errors.last[0]
