"""Chunked processing gives exactly the in-memory results, wherever the chunks are cut."""

import numpy as np
import pytest

import captures
from encspeed_cli import estimators
from encspeed_cli.signal import pulses
from encspeed_cli.analysis.pipeline import Settings, estimate_capture
from encspeed_cli.capture.records import Channel
from encspeed_cli.io import common, read_capture, write_capture


def same(a, b):
    assert a.keys() == b.keys()
    for m in a:
        assert a[m].time.tolist() == b[m].time.tolist(), m
        assert a[m].speed.tolist() == b[m].speed.tolist(), m  # bit for bit
        for key in a[m].counts:
            assert a[m].counts[key].tolist() == b[m].counts[key].tolist(), m


@pytest.mark.parametrize("seed", range(8))
def test_estimators_fed_in_random_pieces(seed):
    """Cut the edge stream at random samples, on edges and on tick samples included."""
    rng = np.random.default_rng(seed)
    n, D = int(rng.integers(500, 6000)), int(rng.integers(1, 80))
    period = float(rng.uniform(2, 3 * D))
    m = np.arange(int(n / period) + 2)
    jitter = rng.normal(0, period / 20, m.size)
    edges = np.unique(np.ceil(rng.uniform(0, period) + m * period + jitter).astype(np.int64))
    edges = edges[(edges > 0) & (edges < n)]
    whole = estimators.estimate_edges(estimators.METHODS, edges, n, D, 1.7)
    cuts = np.unique(np.concatenate([rng.integers(1, n, 25), edges[::7], edges[3::11] + 1,
                                     np.arange(D, n, D)[::5], [n]]))
    bank = estimators.Bank(estimators.METHODS, D, 1.7)
    start = 0
    for cut in cuts.tolist():
        bank.feed(edges[(edges >= start) & (edges < cut)], cut)
        start = cut
    same(bank.estimates(), whole)
    for m in estimators.METHODS:
        assert bank.stats[m].count == len(whole[m])


def noisy_trace(n=30_000, seed=0):
    x = captures.trace(n, period=61.7, seed=seed, noise=0.4)  # noise crosses the band
    rng = np.random.default_rng(seed)
    x[rng.integers(0, n, 40)] += rng.choice([-5.0, 5.0], 40)  # one-sample glitches
    return x


@pytest.mark.parametrize("chunk", [1, 2, 3, 7, 61, 62, 100, 101, 4096])
@pytest.mark.parametrize("min_pulse", [0, 4])
def test_comparator_chunks(chunk, min_pulse):
    x = noisy_trace(8_000)
    ch = Channel("x", x)
    ref = pulses.detect(ch, hysteresis=0.5, min_pulse_samples=min_pulse, edge="both")
    got = pulses.detect(ch, hysteresis=0.5, min_pulse_samples=min_pulse, edge="both",
                        chunk=chunk)
    assert got.edges.tolist() == ref.edges.tolist()
    assert got.glitches == ref.glitches
    if min_pulse:
        assert ref.glitches > 0


@pytest.mark.parametrize("ext", [".h5", ".mat"])
@pytest.mark.parametrize("chunk", [997, 5000, 1 << 22])
def test_lazy_files_equal_in_memory(tmp_path, monkeypatch, ext, chunk):
    """A capture read lazily and processed in chunks gives the in-memory results."""
    x = noisy_trace()
    codes = np.round(x / (20 / 4096)).astype(np.int16)
    path = str(tmp_path / f"c{ext}")
    write_capture(path, {"data": codes}, {"fs": 10_000.0, "scale": 20 / 4096},
                  **({"version": "7.3"} if ext == ".mat" else {}))
    settings = Settings(pul=16, dt=0.005, methods=list(estimators.METHODS), min_pulse=3e-4,
                        reference_dt=0.5)
    eager = estimate_capture(read_capture(path), settings)
    monkeypatch.setattr(common, "EAGER_LIMIT", 0)
    monkeypatch.setattr("encspeed_cli.capture.columns.CHUNK", chunk)
    cap = read_capture(path)
    assert type(cap.channels[0].raw).__name__ == "LazyColumn"
    lazy = estimate_capture(cap, settings)
    same(lazy.estimates, eager.estimates)
    assert lazy.rows == eager.rows
    assert lazy.pulses.count == eager.pulses.count and lazy.pulses.glitches > 0
    assert lazy.reference == eager.reference


def test_lazy_time_vector(tmp_path, monkeypatch):
    import h5py

    path = str(tmp_path / "t.h5")
    with h5py.File(path, "w") as f:
        f["t"] = np.arange(30_000) / 5000.0
        f["x"] = noisy_trace()
    monkeypatch.setattr(common, "EAGER_LIMIT", 0)
    cap = read_capture(path)
    assert cap.fs == 5000.0 and "time vector" in cap.fs_source


def test_mean_does_not_depend_on_chunking():
    from encspeed_cli.estimators.base import Accumulator

    rng = np.random.default_rng(0)
    v = rng.uniform(0, 1e3, 300_000)
    a, b = Accumulator(), Accumulator()
    a.add(v)
    start = 0
    for cut in sorted(rng.integers(0, v.size, 50).tolist()) + [v.size]:
        b.add(v[start:cut])
        start = cut
    assert a.mean == b.mean and a.count == b.count and a.min == b.min and a.max == b.max


def test_large_csv_spilled_equals_in_memory(tmp_path, monkeypatch):
    from encspeed_cli.io import csvfile

    x = noisy_trace()
    path = str(tmp_path / "c.csv")
    with open(path, "w") as f:
        f.write("# voltage = 7\n")
        np.savetxt(f, np.column_stack([np.arange(x.size) / 10_000.0, x]), delimiter=",",
                   header="time,enc", comments="", fmt="%.9g")
    settings = Settings(pul=16, dt=0.005, min_pulse=3e-4, reference_dt=0.5)
    eager = estimate_capture(read_capture(path), settings)
    monkeypatch.setattr(csvfile, "EAGER_BYTES", 0)
    monkeypatch.setattr(csvfile, "BLOCK_BYTES", 4096)  # blocks of ~300 rows
    monkeypatch.setattr("encspeed_cli.capture.columns.CHUNK", 777)
    cap = read_capture(path)
    assert type(cap.channels[0].raw).__name__ == "FileColumn"
    assert cap.fs == 10_000.0 and cap.metadata["voltage"] == 7
    lazy = estimate_capture(cap, settings)
    same(lazy.estimates, eager.estimates)
    assert lazy.rows == eager.rows
    truncated = tmp_path / "t.csv"
    text = open(path).read()
    truncated.write_text(text[: text.rindex(",")])  # the last row lost its second column
    with pytest.raises(Exception, match="truncated"):
        read_capture(str(truncated))
