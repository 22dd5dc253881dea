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
