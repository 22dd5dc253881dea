"""report/jsontext.py: indented JSON identical to json.dumps, on random documents."""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from encspeed_cli.report import jsontext

scalars = (st.none() | st.booleans() | st.integers(-2**70, 2**70)
           | st.floats(allow_nan=True, allow_infinity=True)
           | st.text(st.characters(), max_size=12))
keys = st.text(max_size=8) | st.integers(-5, 5) | st.floats(allow_nan=False, width=16) \
    | st.booleans() | st.none()
documents = st.recursive(scalars, lambda inner: st.lists(inner, max_size=5)
                         | st.tuples(inner, inner)
                         | st.dictionaries(keys, inner, max_size=5), max_leaves=40)


@settings(max_examples=600, deadline=None)
@given(documents, st.sampled_from([0, 1, 2, 4]))
def test_same_text_as_json(doc, indent):
    assert jsontext.dumps(doc, indent) == json.dumps(doc, indent=indent)


def listed(texts, level, indent=1):
    """A list from its items' texts, by jsontext's brackets and joiner."""
    opening, closing = jsontext.brackets(level, indent)
    return opening + jsontext.joiner(level, indent).join(texts) + closing if texts else "[]"


@settings(max_examples=200, deadline=None)
@given(st.lists(st.dictionaries(st.text(max_size=6), scalars, max_size=6), max_size=6))
def test_raw_texts_stand_for_their_objects(rows):
    """Rows encoded one by one at their depth and put in a list by brackets and joiner,
    inside a document, give the text of the whole document encoded at once."""
    texts = [jsontext.dumps_at(r, 2) for r in rows]
    assert listed(texts, 1) == jsontext.dumps_at(rows, 1)
    doc = {"schema": "x", "rows": jsontext.Raw(listed(texts, 1)), "failed": []}
    assert jsontext.dumps(doc) == json.dumps({"schema": "x", "rows": rows, "failed": []},
                                             indent=1)
    if rows:
        assert listed(texts, 1) == "[\n  " + jsontext.joiner(1).join(texts) + "\n ]"


def test_subclasses_and_numpy_floats_are_walked_as_json_walks_them():
    class Name(str):
        pass

    doc = {"a": [np.float64(0.1), Name("x"), True, 1 << 80, math.nan, -math.inf]}
    assert jsontext.dumps(doc) == json.dumps(doc, indent=1)


@pytest.mark.parametrize("bad", [{"a": np.int64(3)}, [object()], {(1, 2): 3}])
def test_what_json_refuses_it_refuses_with_json_error(bad):
    with pytest.raises(TypeError) as ours:
        jsontext.dumps(bad)
    with pytest.raises(TypeError) as theirs:
        json.dumps(bad, indent=1)
    assert str(ours.value) == str(theirs.value)


def test_a_cycle_is_json_error():
    loop = []
    loop.append(loop)
    with pytest.raises(ValueError, match="Circular reference"):
        jsontext.dumps({"a": loop})


flat = st.dictionaries(st.text(st.characters(), max_size=6), scalars, max_size=5)


@settings(max_examples=500, deadline=None)
@given(st.lists(flat | documents, max_size=6), st.integers(0, 3), st.sampled_from([1, 2]))
def test_items_text_is_the_items_joined(items, level, indent):
    """Flat dicts by one C call cut at their ends, anything else item by item: the same text
    (strings holding braces, quotes, commas and newlines included)."""
    want = jsontext.joiner(level, indent).join(
        [jsontext.dumps_at(v, level + 1, indent) for v in items])
    assert jsontext.items_text(items, level, indent) == want
    if items:
        assert listed([want], level, indent) == \
            json.dumps(items, indent=indent).replace("\n", "\n" + " " * (indent * level))


def test_items_text_of_rows_whose_strings_look_like_their_ends():
    rows = [{"a": "},\n  {", "b": '"}'}, {"a": "x}", "b": None}, {"c": 1.5}]
    assert "[\n " + jsontext.items_text(rows, 0) + "\n]" == json.dumps(rows, indent=1)


def test_a_document_with_raw_text_refuses_what_json_refuses_in_json_words():
    with pytest.raises(TypeError, match="^Object of type set is not JSON serializable$"):
        jsontext.dumps({"rows": jsontext.Raw("[]"), "failed": [{1, 2}]})
