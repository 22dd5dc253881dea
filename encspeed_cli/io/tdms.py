"""LabVIEW / NI TDMS captures through npTDMS: channels ``group/channel``, the rate from each
channel's ``wf_increment`` (s), read lazily in slices."""

from __future__ import annotations

import numpy as np

from encspeed_cli.errors import InputError
from encspeed_cli.capture.columns import Column
from encspeed_cli.base.files import atomic_output
from encspeed_cli.io.common import CORRUPT, build_capture, cut_short


def is_tdms(head: bytes) -> bool:
    """A TDMS segment's lead-in tag ``TDSm``."""
    return head[:4] == b"TDSm"


class TdmsColumn(Column):
    """One TDMS channel, read in slices."""

    read_ahead = True  # npTDMS reads the file with numpy, outside the GIL

    def __init__(self, channel):
        self.channel = channel
        self.n = len(channel)
        self.dtype = np.dtype(channel.dtype)

    def _read(self, a: int, b: int) -> np.ndarray:
        return np.asarray(self.channel[a:b])


class _TdmsLog:
    """npTDMS's log records while a file is opened, kept from the user's terminal; the
    first that says the file is cut short, in :attr:`truncated`."""

    def __enter__(self):
        import logging

        self.truncated = None
        handler = logging.Handler()
        handler.emit = self._record
        names = ["nptdms"] + [n for n in logging.Logger.manager.loggerDict
                              if n.startswith("nptdms.")]  # each module has its own handler
        self.saved = []
        for name in names:
            logger = logging.getLogger(name)
            self.saved.append((logger, logger.handlers[:], logger.propagate))
            logger.handlers, logger.propagate = [handler], False
        return self

    def _record(self, record):
        text = record.getMessage()
        if self.truncated is None and ("less data than expected" in text
                                       or "not a multiple of the chunk size" in text):
            self.truncated = text.split(",")[0]

    def __exit__(self, *exc):
        for logger, handlers, propagate in self.saved:
            logger.handlers, logger.propagate = handlers, propagate
        return False


def read_tdms(path: str, allow_truncated: bool = False):
    """Every numeric channel of a TDMS file (kept open for lazy reading); one cut short is
    refused unless ``allow_truncated``."""
    try:
        from nptdms import TdmsFile

        with _TdmsLog() as log:
            f = TdmsFile.open(path)
        if log.truncated:
            try:
                cut_short(path, f"the TDMS file is truncated ({log.truncated}): its last "
                                f"segment holds less data than its header says", allow_truncated)
            except InputError:
                f.close()
                raise
        arrays, attrs, scalars = {}, {}, {}
        for key, value in f.properties.items():
            if isinstance(value, (int, float)):
                scalars[key] = float(value)
        for group in f.groups():
            for channel in group.channels():
                if np.dtype(channel.dtype).kind not in "biuf" or len(channel) < 2:
                    continue
                name = f"{group.name}/{channel.name}"
                arrays[name] = TdmsColumn(channel)
                props = channel.properties
                if "wf_increment" in props and float(props["wf_increment"]) > 0:
                    attrs[name] = {"wf_increment": float(props["wf_increment"])}
    except InputError:
        raise
    except CORRUPT as exc:
        raise InputError(f"{path}: not a readable TDMS file ({exc}); check that it was written "
                         f"completely") from None
    return build_capture(path, arrays, scalars, attrs)


def write_tdms(path: str, arrays: dict, scalars: dict, truth: dict | None = None) -> None:
    """Traces as channels of group ``encspeed`` with ``wf_increment``; the ADC scale, if any,
    applied (TDMS users store volts)."""
    from nptdms import ChannelObject, RootObject, TdmsWriter

    scale = scalars.get("scale", 1.0)
    props = {"wf_increment": 1.0 / scalars["fs"], "wf_start_offset": 0.0}
    root = RootObject({k: float(v) for k, v in scalars.items() if k not in ("fs", "scale")})
    with atomic_output(path, mode=None) as tmp:
        with TdmsWriter(tmp) as writer:
            objects = [root] + [ChannelObject("encspeed", name, np.asarray(a, np.float64) * scale
                                              if np.asarray(a).dtype.kind in "iu" else
                                              np.asarray(a, np.float64), properties=props)
                                for name, a in arrays.items()]
            writer.write_segment(objects)
