"""The switch of encspeed's fast paths: where it takes a path of its own beside a library's
function with the same output, because that path saves at least a fifth of a command's time
or bounds its memory on large files (each with its measured gain in docs/performance.md,
"Fast paths").

``ENCSPEED_LIBRARY_PATHS=1`` in the environment turns every one of them off: the library's
own function runs instead, and every output stays the same. A comma-separated list of
their names (``ENCSPEED_LIBRARY_PATHS=histogram,wav``) turns off only those, to
measure one at a time.
"""

from __future__ import annotations

import os

#: The environment variable.
ENV = "ENCSPEED_LIBRARY_PATHS"
#: Every fast path by name, and the library function it stands beside.
FAST_PATHS = {
    "npy": "numpy.load (a .npy memory-mapped, an .npz member read whole; the own reader "
           "streams both)",
    "mat5": "scipy.io.loadmat (a MAT v5 file read whole; the own reader reads it lazily)",
    "pyarrow": "numpy.loadtxt for each block of a large CSV (pyarrow's reader, where installed)",
    "csv-blocks": "numpy.loadtxt in one process (a large CSV's blocks parsed on two)",
    "wav": "scipy.io.wavfile.read (memory-mapped)",
    "histogram": "numpy.histogram (the fine histogram of a float trace's levels)",
    "student-t": "scipy.stats.t.sf (the pitch test's p-value)",
}


def library_path(name: str) -> bool:
    """Whether the fast path ``name`` (a key of :data:`FAST_PATHS`) gives way to its library:
    ``ENCSPEED_LIBRARY_PATHS`` is 1, or a list that names it."""
    if name not in FAST_PATHS:
        raise KeyError(f"no fast path named {name!r}")
    value = os.environ.get(ENV, "").strip()
    return value == "1" or name in {part.strip() for part in value.split(",")}
