"""What ``encspeed info`` reports about a capture: channels, rate, levels, edges, a rough speed."""

from __future__ import annotations

from dataclasses import dataclass

from encspeed_cli.analysis import (Capture, Pulses, Settings, conditioning_block, mt_whole,
                                   open_capture, scan_capture, window_block)


@dataclass(frozen=True)
class Description:
    """What ``encspeed info`` reports: ``json`` (the ``encspeed.info/1`` object), the capture,
    the chosen channel and its pulses (for the trace figure)."""

    json: dict
    capture: Capture
    channel: object
    pulses: Pulses


def describe(source, pul: int | None = None, fs: float | None = None, ts: float | None = None,
             start: float | None = None, stop: float | None = None,
             **conditioning) -> Description:
    """Channels, rate, levels, edges and a rough speed of a capture.

    Parameters
    ----------
    source : str or Capture
    pul : int, optional
        Pulses per revolution, for the speed in rev/s and the pitch error.
    fs, ts : float, optional
        Sample rate (Hz) or period (s), overriding the file's.
    start, stop : float, optional
        A time window, s.
    **conditioning
        :class:`Settings` fields: ``channel``, ``threshold``, ``hysteresis``, ``edge``,
        ``min_pulse``, ...

    Returns
    -------
    Description
    """
    capture = open_capture(source, fs, ts, start, stop)
    settings = Settings(pul=pul or 1, dt=1.0, reference="mt", **conditioning)
    pulses, _, _, _ = scan_capture(capture, settings, [])
    chosen = capture.channel(pulses.channel)
    rate = mt_whole(pulses.count, pulses.first, pulses.last, capture.fs, 1.0)  # edges per s
    doc = {
        "schema": "encspeed.info/1", "capture": capture.path, "fs_hz": capture.fs,
        "fs_source": capture.fs_source, "duration_s": capture.n / capture.fs,
        "window": window_block(capture),
        "samples": capture.n,
        "channels": [{"name": c.name, "dtype": str(c.raw.dtype), "gain": c.gain,
                      "offset": c.offset, "samples": int(c.raw.size)} for c in capture.channels],
        "channel": pulses.channel, "conditioning": conditioning_block(pulses, settings),
        "edges": pulses.count, "edge_rate_hz": rate, "pul": pul,
        "quality": {k: v for k, v in pulses.quality.items() if pul or k != "pitch_error"},
        "speed_rev_s": rate / (pul * pulses.edges_per_pulse) if pul else None,
    }
    return Description(doc, capture, chosen, pulses)
