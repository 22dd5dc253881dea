"""The exception the library raises for bad input, and the one it raises when stopped.

A message names the parameters it speaks of as data (:class:`Param`), not as text: the
library's own words for one are a keyword argument (``give channel=NAME``), the command
line's its flag (``give --channel NAME``), and each reader of a message renders it in its own
words (:meth:`Said.words`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Param:
    """A parameter named in a message.

    Attributes
    ----------
    name : str
        Its Python name (``channel``, ``reference_dt``).
    value : str or None
        What the message shows with it: None for the name alone (``speeds must be ...``),
        ``""`` for ``name=``, ``"True"`` for a switch, or a placeholder or value (``NAME``,
        ``HZ``).
    """

    name: str
    value: str | None = ""

    def __str__(self) -> str:
        return self.name if self.value is None else f"{self.name}={self.value}"


#: How a reader of a message writes a parameter.
Words = Callable[[Param], str]


class Said:
    """What an exception below says: text and :class:`Param` parts (``str()`` gives the
    library's words). A mixin, so that an interrupt stays no ``Exception``."""

    def __init__(self, *parts):
        self.parts = tuple(parts)
        super().__init__("".join(map(str, self.parts)))

    def __reduce__(self):  # pickled by its parts (a sweep's worker sends it back)
        return type(self), self.parts

    def words(self, name: Words = str) -> str:
        """The message with each parameter written by ``name``."""
        return "".join(name(p) if isinstance(p, Param) else str(p) for p in self.parts)

    def replaced(self, old: str, new: str):
        """The same error with ``old`` replaced by ``new`` in its text (not its parameters)."""
        return type(self)(*(p if isinstance(p, Param) else str(p).replace(old, new)
                            for p in self.parts))


class Message(Said):
    """A line that names parameters (a sweep's line about a failed capture), for the
    reader to render in its words."""

    def __init__(self, *parts):
        self.parts = tuple(parts)

    def __str__(self) -> str:
        return self.words()


def parts_of(message) -> tuple:
    """The parts of a message: a :class:`Said`'s own, or a text as one part."""
    return message.parts if isinstance(message, Said) else (str(message),)


class InputError(Said, ValueError):
    """Bad input: a file, an option value or a capture that cannot be used.

    The message names the problem and the fix in one line; the command line prints it as
    ``error: <message>`` on stderr, its parameters as flags, and exits with status 2.
    """


class Interrupted(Said, KeyboardInterrupt):
    """The work was stopped (Ctrl-C, SIGINT) part way; the message says what was kept and
    how to go on. The command line prints it as ``interrupted: <message>`` on stderr and
    exits with status 130, as a shell does for a process its interrupt ended."""


def lead(what, rest: str) -> tuple:
    """The parts of a message that begins with ``what`` (a name, a :class:`Param` or ``""``
    for none) and goes on with ``rest``."""
    return (what, rest) if what else (rest.lstrip(),)
