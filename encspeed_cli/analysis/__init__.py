"""One capture, start to end: its settings, its scan, its estimates and errors, ``info``
and the acceleration study."""
