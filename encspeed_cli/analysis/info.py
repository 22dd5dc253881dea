"""What ``encspeed info`` reports about a capture: channels, rate, levels, edges, a rough speed."""

from __future__ import annotations

from dataclasses import dataclass

from encspeed_cli.analysis.pipeline import (Capture, Pulses, Settings, mt_whole, open_capture,
                                            scan_capture)
from encspeed_cli.analysis.result import conditioning_block, window_block


#: The quality keys that need ``pul``.
PITCH = ("pitch_error", "pitch_error_reason")


@dataclass(frozen=True)
class Description:
    """What ``encspeed info`` reports: ``json`` (the ``encspeed.info/1`` object), the capture,
    the chosen channel and its pulses (for the trace figure)."""

    json: dict
    capture: Capture
    channel: object
    pulses: Pulses
    #: Why no channel was analysed (its parameters as data), or None.
    error: InputError | None = None


def describe(source, pul: int | None = None, fs: float | None = None, ts: float | None = None,
             start: float | None = None, stop: float | None = None,
             allow_truncated: bool = False, **conditioning) -> Description:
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
    allow_truncated : bool
        Read a file holding fewer samples than its header says, with a warning.
    **conditioning
        :class:`Settings` fields: ``channel``, ``min_pulse``, ``quadrature``, ``step_dir``...

    Returns
    -------
    Description
        Never refused for a readable file: when no channel can be analysed, ``json["error"]``
        says why and the channels are still listed.
    """
    from encspeed_cli.errors import InputError
    from encspeed_cli.signal.probes import pairs, survey

    capture = open_capture(source, fs, ts, start, stop, allow_truncated)
    settings, pul = _settings(pul, conditioning)
    looks = survey(capture)
    try:
        pulses = scan_capture(capture, settings, []).pulses
        error = None
    except InputError as exc:  # a readable file is still described: its channels, and why
        pulses, error = None, exc
    doc = {
        "schema": "encspeed.info/1", "capture": capture.path, "fs_hz": capture.fs,
        "fs_source": capture.fs_source, "duration_s": capture.n / capture.fs,
        "window": window_block(capture), "samples": capture.n,
        "channels": [_channel_row(c, lk) for c, lk in zip(capture.channels, looks)],
        "sampled": _sampled(capture, looks), "pairs": pairs(looks),
        "chosen_because": _because(capture, settings, looks),
        "error": None if error is None else str(error), "pul": pul}
    if pulses is None:
        doc.update(channel=None, conditioning=None, edges=None, edge_rate_hz=None,
                   quality=None, speed_rev_s=None)
        return Description(doc, capture, None, None, error)
    rate = mt_whole(pulses.count, pulses.first, pulses.last, capture.fs, 1.0)  # edges per s
    doc.update({
        "channel": pulses.channel, "conditioning": conditioning_block(pulses, settings),
        "edges": pulses.count, "edge_rate_hz": rate,
        "quality": {k: v for k, v in pulses.quality.items() if pul or k not in PITCH} or None,
        "speed_rev_s": rate / (pul * pulses.edges_per_pulse) if pul else None,
    })
    doc.update({k: v for k in ("quadrature", "step_dir", "gray")
                if (v := getattr(pulses, k)) is not None})
    first = (pulses.signed_block or {}).get("channels", [pulses.channel])[0]
    return Description(doc, capture, capture.channel(first), pulses)


def _settings(pul: int | None, conditioning: dict) -> tuple[Settings, int | None]:
    """The Settings of the scan and the pul reported: as given, or 2^N for N code lines."""
    settings = Settings(pul=pul or (None if conditioning.get("gray") else 1), dt=1.0,
                        reference="mt", **conditioning)
    return settings, pul or (settings.pul if settings.gray else None)


def _channel_row(c, lk) -> dict:
    """One channel of the ``channels`` list: its data, and how its sampled blocks look."""
    return {"name": c.name, "dtype": str(c.raw.dtype), "gain": c.gain, "offset": c.offset,
            "samples": int(c.raw.size), "switches_sampled": lk.switches,
            "rising_per_s": lk.rising_per_s, "duty": lk.duty, "pulse_like": lk.pulse_like}


def _sampled(capture: Capture, looks) -> dict:
    """How the channel columns were measured: ``whole`` (every switch of the capture, the
    logic probes of a file that lists them), else the blocks read."""
    from encspeed_cli.signal.probes import _blocks

    if looks and all(lk.whole for lk in looks):
        return {"whole": True, "blocks": 1, "samples": capture.n}
    spans = _blocks(capture.n)
    return {"whole": False, "blocks": len(spans), "samples": int(sum(b - a for a, b in spans))}


def _because(capture: Capture, settings: Settings, looks) -> str:
    """Why the channel analysed is that one."""
    if settings.quadrature:
        return "quadrature pair (its channels as given, else found by name or pulses)"
    if settings.step_dir:
        return "step/direction pair given"
    if settings.gray:
        return "code lines given (least significant bit first)"
    if settings.channel is not None:
        return "given"
    if len(looks) == 1:
        return "the only channel"
    pulse_like = sum(lk.pulse_like for lk in looks)
    over = "over every switch of the capture" if all(lk.whole for lk in looks) else \
        "over blocks spread over the capture"
    return (f"the most pulse-like of the {pulse_like} of {len(looks)} channels with pulses, "
            f"{over} (near its levels, regular, busy)")
