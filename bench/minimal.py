"""The minimal script `make bench` compares a whole `encspeed estimate` process against.

Reads one trace from FILE (.mat v5 with scipy.io, .h5 with h5py, .csv with pandas' default
``read_csv``), turns the ADC codes into volts with the file's ``scale`` as a user would,
thresholds them half way between their extremes, finds the rising edges and computes one
period estimator (revolutions per second between consecutive edges, 160 ppr), printing the
mean. Nothing else: no levels histogram, hysteresis, reference, diagnostics or report.

    python bench/minimal.py FILE
"""

import sys

import numpy as np


def read(path):
    if path.endswith(".csv"):
        import pandas as pd

        frame = pd.read_csv(path, comment="#")
        return frame.iloc[:, -1].to_numpy(), None
    if path.endswith((".h5", ".hdf5")):
        import h5py

        with h5py.File(path, "r") as f:
            return f["data"][()] * f.attrs["scale"], float(f.attrs["fs"])
    import scipy.io

    m = scipy.io.loadmat(path)
    return np.ravel(m["data"]) * float(np.ravel(m["scale"])[0]), float(np.ravel(m["fs"])[0])


def main(path):
    x, fs = read(path)
    fs = fs or 1e5
    mid = 0.5 * (float(x.min()) + float(x.max()))
    high = x > mid
    rising = np.flatnonzero(high[1:] & ~high[:-1]) + 1
    period = fs / np.diff(rising) / 160.0  # rev/s between consecutive edges
    print(f"{rising.size} edges, mean period estimate {period.mean():.6g} rev/s")


if __name__ == "__main__":
    main(sys.argv[1])
