"""Indented JSON text, character for character ``json.dumps(obj, indent=N)``, faster.

Python's ``json`` module encodes in C only without an indent; with one (every document
encspeed writes is indented, one space per level), it walks the whole object in Python:
0.75 s for the 19 200 rows of a sweep of 600 small captures. Here every dict or list of
plain scalars (``str``, ``int``, ``float``, ``bool``, None, exactly those types) is encoded by
the C encoder in one call: its items separated by the comma, the newline and the indent
they would have, which the C encoder writes as given. That is the same text, because a
string's escapes never hold a raw newline (``ensure_ascii``), and a scalar is written by the
same functions (``float.__repr__``, ``NaN``, ``Infinity``) either way. Anything else is walked
here as ``json`` walks it; an object ``json`` cannot encode raises the TypeError ``json`` would,
in its words.

:class:`Raw` puts text already encoded (by :func:`dumps_at`) in its place, so that a sweep's
rows, encoded capture by capture while it runs, are not encoded again at the end.
"""

from __future__ import annotations

import json
from itertools import chain

#: The types a flat container may hold to go to the C encoder in one call.
_PLAIN = frozenset((str, int, float, bool, type(None)))
_encode_str = json.encoder.encode_basestring_ascii
_INF = float("inf")


class Raw:
    """Text already encoded at its place in the document (see :func:`dumps_at`)."""

    __slots__ = ("text",)

    def __init__(self, text: str):
        self.text = text


class _Unsupported(Exception):
    """An object ``json`` cannot encode either: its TypeError's message."""


def dumps(obj, indent: int = 1) -> str:
    """``json.dumps(obj, indent=indent)``, the same text (:class:`Raw` aside)."""
    return dumps_at(obj, 0, indent)


def dumps_at(obj, level: int, indent: int = 1) -> str:
    """The text of ``obj`` as ``json.dumps(..., indent=indent)`` writes it ``level`` levels
    deep (the level of the container holding it, plus one; 0 for the document itself)."""
    try:
        return _text(obj, level, " " * indent)
    except _Unsupported as exc:
        raise TypeError(str(exc)) from None  # json's own words
    except RecursionError:  # a cycle (json: ValueError) or a nesting too deep (json too)
        return json.dumps(obj, indent=indent)


def brackets(level: int, indent: int = 1) -> tuple[str, str]:
    """What opens and what closes a list ``level`` deep holding items, as ``json`` writes
    it (an empty list is ``[]``): the items, joined by :func:`joiner`, go between."""
    return "[\n" + " " * (indent * (level + 1)), "\n" + " " * (indent * level) + "]"


def joiner(level: int, indent: int = 1) -> str:
    """What separates the items of a list ``level`` deep (see :func:`brackets`)."""
    return ",\n" + " " * (indent * (level + 1))


def items_text(items: list, level: int, indent: int = 1) -> str:
    """``joiner(level).join(dumps_at(item, level + 1) for item in items)``: the items of a
    list ``level`` deep as they stand between its brackets, in one call to the C encoder
    when they are dicts of plain scalars (a sweep's rows).

    Their C text, every separator a comma, newline and the items' indent, is cut at
    ``},<newline>`` between them: in a dict of scalars only the end of the dict is written
    ``}`` and then a separator (a string ends at its quote, and holds no raw newline).
    """
    items = list(items)
    if not (items and set(map(type, items)) == {dict} and all(items)
            and set(map(type, chain.from_iterable(items))) == {str}
            and set(map(type, chain.from_iterable(map(dict.values, items)))) <= _PLAIN):
        return joiner(level, indent).join([dumps_at(v, level + 1, indent) for v in items])
    outer, inner = " " * (indent * (level + 1)), " " * (indent * (level + 2))
    text = json.dumps(items, separators=(",\n" + inner, ": "))[2:-2]
    return "{\n" + inner + text.replace("},\n" + inner + "{",
                                          "\n" + outer + "},\n" + outer + "{\n" + inner) + \
        "\n" + outer + "}"


def _text(obj, level: int, ind: str) -> str:
    if type(obj) is Raw:
        return obj.text
    text = _scalar(obj)
    if text is not None:
        return text
    inner = "\n" + ind * (level + 1)
    if isinstance(obj, (list, tuple)):
        if not obj:
            return "[]"
        if type(obj) is list and set(map(type, obj)) <= _PLAIN:
            body = json.dumps(obj, separators=("," + inner, ": "))[1:-1]
        else:
            body = ("," + inner).join([_text(v, level + 1, ind) for v in obj])
        return "[" + inner + body + "\n" + ind * level + "]"
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        if type(obj) is dict and set(map(type, obj)) == {str} and \
                set(map(type, obj.values())) <= _PLAIN:
            body = json.dumps(obj, separators=("," + inner, ": "))[1:-1]
        else:
            body = ("," + inner).join([_key(k) + ": " + _text(v, level + 1, ind)
                                       for k, v in obj.items()])
        return "{" + inner + body + "\n" + ind * level + "}"
    raise _Unsupported(f"Object of type {obj.__class__.__name__} is not JSON serializable")


def _scalar(obj) -> str | None:
    """A string, number, boolean or None as ``json`` writes it; None for anything else."""
    if isinstance(obj, str):
        return _encode_str(obj)
    if obj is None:
        return "null"
    if obj is True:
        return "true"
    if obj is False:
        return "false"
    if isinstance(obj, int):
        return int.__repr__(obj)
    if isinstance(obj, float):
        return _float(obj)
    return None


def _key(key) -> str:
    """A dict key as ``json`` writes it: a string, or a number, boolean or None written as
    a value and quoted."""
    if isinstance(key, str):
        return _encode_str(key)
    text = _scalar(key)
    if text is None:
        raise _Unsupported(f"keys must be str, int, float, bool or None, not "
                           f"{key.__class__.__name__}")
    return _encode_str(text)


def _float(value: float) -> str:
    if value != value:
        return "NaN"
    if value == _INF:
        return "Infinity"
    if value == -_INF:
        return "-Infinity"
    return float.__repr__(value)
