"""Grbl's own account of grbl_cnc_2.sr: its status reports, decoded from the RX probe.

The logic analyzer's RX line (probe 3, 115200 baud 8N1 at 2 MHz) holds every character Grbl
sent; about every 0.6 s a status report ``<Run,MPos:x,y,z,WPos:x,y,z,...>``. This decoder is
the tests' own (a start bit found on a falling edge, eight data bits read at their middles, a
stop bit checked), independent of encspeed's pulse chain, so the Y axis' work position in the
reports is a time-resolved truth for its STEP line.
"""

import os
import re

import numpy as np

from cli_run import ROOT

GRBL = os.path.join(ROOT, "tests", "data", "sigrok", "grbl_cnc", "grbl_cnc_2.sr")
BAUD = 115200
REPORT = re.compile(r"<(\w+),MPos:[^,]+,[^,]+,[^,]+,WPos:([-\d.]+),([-\d.]+),([-\d.]+)")


def uart_bytes(line: np.ndarray, fs: float, baud: float = BAUD):
    """The bytes of an idle-high 8N1 line and the time (s) of each one's start bit."""
    high = np.asarray(line) > 0.5
    bit = fs / baud
    falls = np.flatnonzero(high[:-1] & ~high[1:]) + 1
    out, times, busy_until = [], [], -1
    for f in falls.tolist():
        if f < busy_until:
            continue
        centres = (f + bit * (np.arange(10) + 0.5)).astype(np.int64)
        if centres[-1] >= high.size:
            break
        bits = high[centres]
        if bits[0] or not bits[9]:  # no start bit, or a framing error: not a byte
            continue
        out.append(int(np.dot(bits[1:9], 1 << np.arange(8))))
        times.append(f / fs)
        busy_until = int(f + 9.5 * bit)
    return bytes(out), np.array(times)


def status_reports(path: str = GRBL):
    """``(t_s, state, y_mm)`` of every status report, the time that of its ``<``."""
    from encspeed_cli.io import read_capture

    capture = read_capture(path)
    rx = next(ch for ch in capture.channels if ch.name == "RX")
    data, times = uart_bytes(np.asarray(rx.raw[:]), capture.fs)
    text = data.decode("ascii", "replace")
    return [(float(times[m.start()]), m.group(1), float(m.group(3)))
            for m in REPORT.finditer(text)]


def moves_from_reports(reports):
    """``(distance_mm, cruise_mm_s)`` of each move the reports show: the Y travel between two
    reports at rest, and the median of the speeds between consecutive reports inside it that
    are within 1 % of its fastest (the cruise)."""
    found, start, speeds = [], None, []
    for (t0, s0, y0), (t1, s1, y1) in zip(reports[:-1], reports[1:]):
        if y1 != y0 and start is None:
            start = y0
        if start is not None:
            speeds.append(abs(y1 - y0) / (t1 - t0))
        if start is not None and y1 == y0 and y1 != start:
            top = max(speeds)
            found.append((abs(y0 - start), float(np.median([v for v in speeds
                                                            if v >= 0.99 * top]))))
            start, speeds = None, []
    return found
