"""The one inflater of deflated streams (HDF5 chunks, MAT v5 compressed variables).

ISA-L's, through ``isal`` (a dependency), where it is installed: it inflates 2-2.5 times as
fast as zlib on this project's captures (20 MB of samples: 0.05 s against 0.11-0.13 s on
one core), outside the GIL like zlib. Python's zlib otherwise. Both give the same bytes;
a damaged stream raises one of :data:`ERRORS`.
"""

from __future__ import annotations

import zlib

try:
    from isal import isal_zlib as _isal
except ImportError:  # a platform with no isal wheel: zlib, slower, the same bytes
    _isal = None

#: The module inflating: isal's zlib interface, or zlib.
ENGINE = _isal or zlib
#: What a damaged stream raises, whichever inflates.
ERRORS = (zlib.error,) + ((_isal.error,) if _isal else ())


def decompressobj():
    """A decompressor of one zlib stream (``decompress(data, max_length)``, ``eof``,
    ``unconsumed_tail``), as ``zlib.decompressobj()``."""
    return ENGINE.decompressobj()
