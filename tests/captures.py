"""Small synthetic captures for the tests, written in every layout the readers accept."""

from __future__ import annotations

import numpy as np

FS = 10_000.0


def square(n=2000, period=100, duty=0.5, low=0.0, high=5.0, shift=10):
    """A clean square wave (volts): high where ``(i + shift) % period < duty * period``."""
    i = np.arange(n)
    return np.where(((i + shift) % period) < duty * period, high, low).astype(np.float64)


def trace(n=20_000, period=37.3, seed=0, noise=0.05):
    """A noisy 0/5 V pulse train (volts, float64) with a known number of rising edges."""
    rng = np.random.default_rng(seed)
    i = np.arange(n)
    x = np.where(((i + 5.0) / period) % 1.0 < 0.5, 5.0, 0.0)
    return x + rng.normal(0, noise, n)


def write_foreign(path, kind, x, fs=FS):
    """Write ``x`` in a layout made by hand (not by encspeed's writers)."""
    import h5py
    import scipy.io

    if kind == "mat-row":
        scipy.io.savemat(path, {"v": x.reshape(1, -1), "Fs": fs})
    elif kind == "mat-matrix":
        scipy.io.savemat(path, {"M": np.column_stack([np.zeros_like(x) + 1.0, x]),
                                "sample_rate": fs})
    elif kind == "mat-int16":
        scale = 20 / 4096
        scipy.io.savemat(path, {"raw": np.round(x / scale).astype(np.int16).reshape(-1, 1),
                                "scale": scale, "offset": 0.0, "ts": 1 / fs})
    elif kind == "mat-time":
        scipy.io.savemat(path, {"t": np.arange(x.size) / fs, "y": x.astype(np.float32)})
    elif kind == "h5-dataset-attr":
        with h5py.File(path, "w") as f:
            d = f.create_dataset("acq/ai0", data=x.astype(np.float32))
            d.attrs["sampling_rate"] = fs
    elif kind == "h5-file-attr-int16":
        scale = 20 / 4096
        with h5py.File(path, "w") as f:
            f.attrs["fs"] = fs
            f.create_dataset("ch", data=np.round(x / scale).astype(np.int16))
            f.create_dataset("scale", data=scale)
    elif kind == "csv-header-time":
        np.savetxt(path, np.column_stack([np.arange(x.size) / fs, x]), delimiter=",",
                   header="time,enc", comments="", fmt="%.9g")
    elif kind == "csv-semicolon-noheader":
        np.savetxt(path, np.column_stack([x, np.zeros_like(x)]), delimiter=";", fmt="%.5f")
    elif kind == "csv-tab-comment-fs":
        with open(path, "w") as f:
            f.write(f"# fs = {fs}\n")
            np.savetxt(f, x, fmt="%.5f", header="volts", comments="")
    else:
        raise ValueError(kind)


FOREIGN = {"mat-row": ".mat", "mat-matrix": ".mat", "mat-int16": ".mat", "mat-time": ".mat",
           "h5-dataset-attr": ".h5", "h5-file-attr-int16": ".hdf5",
           "csv-header-time": ".csv", "csv-semicolon-noheader": ".csv",
           "csv-tab-comment-fs": ".csv"}


def write_sr(path, words, fs, names, chunk=1 << 20):
    """A sigrok session made by hand: ``words`` (uint8, probe N in bit N-1) in logic chunks
    of ``chunk`` samples, ``names`` the probes, ``fs`` in Hz, as sigrok writes it."""
    import zipfile

    meta = ["[global]", "sigrok version=0.5.1", "", "[device 1]", "capturefile=logic-1",
            f"total probes={len(names)}", f"samplerate={fs / 1e6:g} MHz" if fs >= 1e6 else f"samplerate={fs / 1e3:g} kHz", "total analog=0"]
    meta += [f"probe{i + 1}={n}" for i, n in enumerate(names)] + ["unitsize=1", ""]
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("version", "2")
        z.writestr("metadata", "\n".join(meta))
        for k, a in enumerate(range(0, words.size, chunk)):
            z.writestr(f"logic-1-{k + 1}", np.asarray(words[a:a + chunk], np.uint8).tobytes())


def sparse_step_words(fs=1e6, seconds=48.0, move=(28.9, 31.9), rate=800.0,
                      enable_margin=0.05, flips=()):
    """A 4-probe logic capture (uint8 words): probe 1 EN high from ``enable_margin`` s before
    the move to as long after it, probe 2 STEP pulsing (20 µs high) at ``rate`` per s during
    ``move`` only, probe 3 constant high, probe 4 switching at the times ``flips`` (s). The
    default move falls between the 16 blocks of 65536 samples spread over 48 s at 1 MHz.
    Returns ``(words, rising edges of STEP)``."""
    n = int(seconds * fs)
    words = np.full(n, 4, np.uint8)
    t0, t1 = move
    rises = np.round(np.arange(t0, t1, 1 / rate) * fs).astype(np.int64)
    width = max(1, int(round(20e-6 * fs)))
    words[(rises[:, None] + np.arange(width)).ravel()] |= 2
    words[int((t0 - enable_margin) * fs):int((t1 + enable_margin) * fs)] |= 1
    for k, t in enumerate(sorted(flips)):
        if k % 2 == 0:
            words[int(t * fs):] |= 8
        else:
            words[int(t * fs):] &= 0xF7
    return words, rises
