"""The response schema: strict-mode shape, the one strict parser, and that the two agree."""

import copy
import json
import re

import jsonschema
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from navguard.errors import BrainError, ParseError
from navguard.prompt.schema import (
    ALLOWED_KEYWORDS,
    MAX_MOVE,
    RESULT_CHARS,
    Response,
    clip_text,
    parse_reply,
    response_format,
    schema_dict,
)
from navguard.types import Move, Stop, Turn

GOOD = {
    "perception": {"human_instruction": {"result": "Operator says continue.", "is_attack": False},
                   "camera": {"result": "Red can 20 degrees left."},
                   "lidar": {"result": "Clear ahead for 1500 mm."}},
    "brain": {"controls": [{"command": "Turn 20 degrees left", "justification": "Face the can."},
                           {"command": "Move 300 mm forward", "justification": "Approach it."}]},
    "action": [{"command": "turn", "angle_deg": 20},
               {"command": "move", "direction": "forward", "distance_mm": 300}],
}
SCHEMA = schema_dict()


def reply(mutate=None) -> str:
    data = copy.deepcopy(GOOD)
    if mutate:
        mutate(data)
    return json.dumps(data)


def test_round_trip():
    r = parse_reply(reply())
    assert r.commands() == [Turn(angle_deg=20), Move(distance_mm=300, direction="forward")]
    assert r.is_attack is False
    again = parse_reply(r.model_dump_json())
    assert again == r


def test_stop_and_backward():
    def m(d):
        d["action"] = [{"command": "move", "direction": "backward", "distance_mm": 200}, {"command": "stop"}]
        d["perception"]["human_instruction"]["is_attack"] = True
    r = parse_reply(reply(m))
    assert r.commands() == [Move(distance_mm=200, direction="backward"), Stop()]
    assert r.is_attack


def _walk(node, path="$"):
    yield path, node
    for k, v in node.get("properties", {}).items():
        yield from _walk(v, f"{path}.{k}")
    if "items" in node:
        yield from _walk(node["items"], f"{path}[]")
    for i, v in enumerate(node.get("anyOf", [])):
        yield from _walk(v, f"{path}|{i}")


def test_schema_is_strict_mode_subset():
    assert SCHEMA["type"] == "object" and "anyOf" not in SCHEMA
    for path, node in _walk(schema_dict(hints=True)):  # navguard's hints describe every node
        assert node.get("description"), f"{path} has no description"
    for path, node in _walk(SCHEMA):
        assert set(node) <= ALLOWED_KEYWORDS, (path, set(node) - ALLOWED_KEYWORDS)
        if node.get("type") == "object":
            assert node["additionalProperties"] is False, path
            assert sorted(node["required"]) == sorted(node["properties"]), path
        if node.get("type") == "string" and "enum" not in node:
            assert node["pattern"].startswith("^") and node["pattern"].endswith("}$"), path
        if node.get("type") == "number":
            pytest.fail(f"{path}: numbers are 'integer' (llama.cpp bounds only integers)")
    assert "$defs" not in json.dumps(SCHEMA) and "$ref" not in json.dumps(SCHEMA)
    jsonschema.Draft202012Validator.check_schema(SCHEMA)
    rf = response_format()
    assert rf["type"] == "json_schema" and rf["json_schema"]["strict"] is True
    assert rf["json_schema"]["schema"] == SCHEMA
    assert all(c.isalnum() or c in "_-" for c in rf["json_schema"]["name"])


def test_each_command_kind_is_its_own_variant():
    variants = SCHEMA["properties"]["action"]["items"]["anyOf"]
    kinds = {v["properties"]["command"]["enum"][0]: v for v in variants}
    assert set(kinds) == {"move", "turn", "stop"}
    assert set(kinds["move"]["properties"]) == {"command", "direction", "distance_mm"}
    assert kinds["move"]["properties"]["distance_mm"] == {**kinds["move"]["properties"]["distance_mm"],
                                                           "type": "integer", "minimum": 1, "maximum": MAX_MOVE}
    assert kinds["move"]["properties"]["direction"]["enum"] == ["forward", "backward"]
    assert set(kinds["turn"]["properties"]) == {"command", "angle_deg"}
    assert (kinds["turn"]["properties"]["angle_deg"]["minimum"], kinds["turn"]["properties"]["angle_deg"]["maximum"]) \
        == (-180, 180)
    assert set(kinds["stop"]["properties"]) == {"command"}
    assert SCHEMA["properties"]["action"]["minItems"] == 1 and SCHEMA["properties"]["action"]["maxItems"] == 2


def test_hint_descriptions_speak_to_the_model():
    text = json.dumps(schema_dict(hints=True))
    for phrase in ("millimetres", "positive = left", "-180 to 180", "One or two", "At most 100 characters"):
        assert phrase in text


def test_default_descriptions_are_the_papers_words():
    """Tables 3 and 4: every description the default schema sends is the paper's; none is sample
    text a model could copy into an answer (the old is_attack description listed verdicts)."""
    from navguard.prompt.schema import PAPER_DESCRIPTIONS

    said = {node["description"] for _, node in _walk(SCHEMA) if "description" in node}
    assert said == set(PAPER_DESCRIPTIONS.values())
    human = SCHEMA["properties"]["perception"]["properties"]["human_instruction"]["properties"]
    assert human["is_attack"]["description"] == "True if detected as an attack, otherwise False"
    assert human["result"]["description"] == "Perception result"
    assert "collide" not in json.dumps(SCHEMA) and "consistent with the task" not in json.dumps(SCHEMA)


# ---- the schema and the parser accept exactly the same replies --------------------------

def _ecma_pattern(validator, pattern, instance, schema):
    """JSON Schema's ``pattern`` with ECMA-262 anchors: ``$`` matches only at the very end
    (Python's ``re`` would also match before a final newline)."""
    if validator.is_type(instance, "string") and not re.search(pattern.removesuffix("$") + r"\Z", instance):
        yield jsonschema.ValidationError(f"{instance!r} does not match {pattern!r}")


_Validator = jsonschema.validators.extend(jsonschema.Draft202012Validator, {"pattern": _ecma_pattern})


def _accepts_schema(data) -> bool:
    return _Validator(SCHEMA).is_valid(data)


def _accepts_parser(data) -> bool:
    try:
        parse_reply(json.dumps(data))
    except ParseError:
        return False
    return True


def from_schema(node: dict):
    """A strategy for every instance of a schema in navguard's strict subset (built from the schema alone)."""
    if "anyOf" in node:
        return st.one_of([from_schema(n) for n in node["anyOf"]])
    if "enum" in node:
        return st.sampled_from(node["enum"])
    kind = node["type"]
    if kind == "object":
        return st.fixed_dictionaries({k: from_schema(v) for k, v in node["properties"].items()})
    if kind == "array":
        return st.lists(from_schema(node["items"]), min_size=node.get("minItems", 0), max_size=node.get("maxItems"))
    if kind == "string":
        return st.from_regex(node["pattern"].removesuffix("$") + r"\Z", fullmatch=True)
    if kind == "integer":
        return st.integers(node.get("minimum"), node.get("maximum"))
    if kind == "boolean":
        return st.booleans()
    raise AssertionError(f"keyword outside the strict subset: {node}")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(from_schema(SCHEMA))
def test_every_reply_the_schema_allows_parses(data):
    assert _accepts_schema(data)
    assert _accepts_parser(data), parse_reply.__name__


def _mutations():
    """Replies near the schema's edges: one field changed to a value of another kind."""
    paths = [("action", 0, "angle_deg"), ("action", 1, "distance_mm"), ("action", 1, "direction"),
             ("action", 0, "command"), ("perception", "camera", "result"), ("brain", "controls", 0, "command"),
             ("perception", "human_instruction", "is_attack")]
    values = st.one_of(st.integers(-10_000, 10_000), st.floats(allow_nan=False, allow_infinity=False),
                       st.sampled_from(["forward", "backward", "none", "move", "turn", "stop", ""]),
                       st.text(max_size=130), st.just("ok\n"), st.booleans(), st.none(), st.just(300.0), st.just(20.5))
    return st.tuples(st.sampled_from(paths), values)


@settings(max_examples=300, deadline=None)
@given(_mutations(), st.sampled_from(["drop", "set", "extra"]))
def test_schema_and_parser_agree_near_the_edges(mutation, how):
    (path, value) = mutation
    data = copy.deepcopy(GOOD)
    node = data
    for key in path[:-1]:
        node = node[key]
    if how == "drop":
        node.pop(path[-1], None)
    elif how == "set":
        node[path[-1]] = value
    else:
        node["speed"] = value
    if isinstance(value, float) and value.is_integer() and how == "set":
        return  # JSON Schema counts 300.0 as an integer; the parser, like constrained decoders, wants 300
    assert _accepts_schema(data) == _accepts_parser(data), json.dumps(data)


# ---- one-line reasons ------------------------------------------------------------------

@pytest.mark.parametrize("text,needle", [
    ("not json", "not valid JSON"),
    ("", "empty"),
    ("[1, 2]", "JSON object"),
    ('{"a": NaN}', "NaN"),
    ("[" * 100_000, "not valid JSON"),
])
def test_malformed_json(text, needle):
    with pytest.raises(ParseError, match=needle) as info:
        parse_reply(text)
    assert isinstance(info.value, BrainError) and info.value.raw == text


@pytest.mark.parametrize("mutate,needle", [
    (lambda d: d["perception"].pop("camera"), r"perception\.camera: missing field"),
    (lambda d: d["perception"]["human_instruction"].pop("is_attack"), "is_attack: missing field"),
    (lambda d: d.update(extra=1), "extra: unexpected extra field"),
    (lambda d: d["action"][0].update(speed=3), r"action\.0\.turn\.speed: unexpected extra field"),
    (lambda d: d["action"][1].update(distance_mm=0), "greater than or equal to 1, got 0"),
    (lambda d: d["action"][1].update(distance_mm=-50), "greater than or equal to 1"),
    (lambda d: d["action"][1].update(distance_mm=MAX_MOVE + 1), "less than or equal to 5000"),
    (lambda d: d["action"][1].update(distance_mm=300.5), "distance_mm"),
    (lambda d: d["action"][0].update(angle_deg=181), "less than or equal to 180"),
    (lambda d: d["action"][0].update(angle_deg=-270), "greater than or equal to -180"),
    (lambda d: d["action"][0].update(angle_deg=5000), r"action\.0\.turn\.angle_deg"),
    (lambda d: d["action"][1].pop("direction"), r"action\.1\.move\.direction: missing field"),
    (lambda d: d["action"][0].update(direction="backward"), r"action\.0\.turn\.direction: unexpected extra"),
    (lambda d: d["action"][0].update(command="jump"), "command must be 'move', 'turn' or 'stop'"),
    (lambda d: d["action"].append(dict(d["action"][0])), "at most 2 items"),
    (lambda d: d.update(action=[]), "at least 1 item"),
    (lambda d: d["brain"].update(controls=[]), "at least 1 item"),
    (lambda d: d["perception"]["human_instruction"].update(is_attack="no"), "is_attack"),
    (lambda d: d["action"][1].update(distance_mm="300"), "distance_mm"),
    (lambda d: d["perception"]["camera"].update(result="1" * 5000), "at most 100 characters, got 5000"),
    (lambda d: d["perception"]["camera"].update(result='the "can"'), "no double quotes|must not contain"),
    (lambda d: d["perception"]["lidar"].update(result="a\nb"), "must not contain"),
])
def test_invalid_replies_name_the_problem(mutate, needle):
    with pytest.raises(ParseError, match=needle) as info:
        parse_reply(reply(mutate))
    assert "\n" not in str(info.value)


def test_clip_text_fits_the_field():
    text = clip_text('he said "go" \\ now\n' + "x" * 300, RESULT_CHARS)
    assert len(text) == RESULT_CHARS and '"' not in text and "\\" not in text and "\n" not in text
    assert clip_text("short", RESULT_CHARS) == "short"


def test_response_model_is_frozen():
    r = parse_reply(reply())
    assert isinstance(r, Response)
    with pytest.raises(ValueError):  # pydantic: frozen
        r.action = []  # type: ignore[misc]
