"""onepass.py and levels.LevelsTally: a lazy trace read once gives every switch, level and
hysteresis the plain two reads give, whatever the trace, the chunk size or the options;
and it is really read once (a counting reader), except in the documented fallbacks."""

import threading

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st

from encspeed_cli.signal import levels as levels_module
from encspeed_cli.signal import onepass
from encspeed_cli.capture.columns import Column, chunks
from encspeed_cli.capture.records import Channel
from encspeed_cli.errors import InputError
from encspeed_cli.io import read_capture
from encspeed_cli.signal.pulses import scan


class Counted(Column):
    """A trace in memory seen as a lazy one, counting the samples read."""

    def __init__(self, x):
        self.x, self.n, self.dtype, self.read = x, x.size, x.dtype, 0

    def _read(self, a, b):
        self.read += b - a
        return self.x[a:b]


def both(x, chunk, gain=1.0, **options):
    """(the plain scan of the array, the scan of it as a lazy trace, samples read lazily)."""
    plain = scan(Channel("x", x, gain), keep=True, chunk=chunk, **options)
    lazy = Counted(x)
    once = scan(Channel("x", lazy, gain), keep=True, chunk=chunk, **options)
    return plain, once, lazy.read


def same(a, b):
    assert a.edges.tolist() == b.edges.tolist()
    assert (a.low, a.high, a.threshold, a.hysteresis, a.glitches) == \
        (b.low, b.high, b.threshold, b.hysteresis, b.glitches)


def pulses(n, period, seed, noise, dtype):
    rng = np.random.default_rng(seed)
    phase = np.arange(n) / period + rng.uniform()
    x = np.where(phase % 1 < 0.45, 5.0, 0.0) + rng.normal(0, noise, n)
    if dtype == np.int16:
        return np.round(x / 0.005).astype(np.int16)
    return x.astype(dtype)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(500, 60_000), period=st.floats(3.0, 400.0), seed=st.integers(0, 10**6),
       noise=st.floats(0.0, 0.6), dtype=st.sampled_from([np.int16, np.float64, np.float32]),
       chunk=st.integers(64, 70_000), spikes=st.integers(0, 5), min_pulse=st.integers(0, 4),
       edge=st.sampled_from(["rising", "falling", "both"]))
# a first chunk of one level whose noise is a denormal: too narrow a span for numpy's bins
@example(n=500, period=115.0, seed=1, noise=5e-324, dtype=np.float64, chunk=64, spikes=0,
         min_pulse=0, edge="rising")
def test_one_read_equals_two(n, period, seed, noise, dtype, chunk, spikes, min_pulse, edge):
    x = pulses(n, period, seed, noise, dtype)
    rng = np.random.default_rng(seed + 1)
    for at in rng.integers(0, n, spikes):  # outliers anywhere, late ones too
        x[at] = np.iinfo(np.int16).max // 3 if dtype == np.int16 else rng.normal(0, 40)
    try:
        plain, once, _ = both(x, chunk, edge=edge, min_pulse_samples=min_pulse)
    except InputError as exc:  # a trace the plain reads refuse is refused alike
        with pytest.raises(InputError) as lazy:
            scan(Channel("x", Counted(x)), chunk=chunk, edge=edge, min_pulse_samples=min_pulse)
        assert str(lazy.value) == str(exc)
        return
    same(plain, once)


def test_a_simulated_capture_is_read_once(tmp_path, monkeypatch):
    """A long int16 capture with noise, spikes and a pitch error: one read, same edges."""
    from encspeed_cli.sim import simulate as sim

    path = str(tmp_path / "c.npy")
    sim.write(path, sim.Model(profile="constant:14", duration_s=3.0, seed=5))
    x = np.asarray(read_capture(path, fs=1e5).channels[0].raw)
    plain, once, read = both(x, 1 << 16)
    same(plain, once)
    assert read <= x.size + 2  # the samples once (and sample 0 twice, for the start state)


def test_a_float_trace_is_read_once():
    x = pulses(200_000, 41.3, 3, 0.05, np.float64)
    x[-5] = 8.0  # a late outlier stretches the range: kept exactly, still decided
    plain, once, read = both(x, 1 << 14)
    same(plain, once)
    assert read <= x.size + 2


def test_levels_that_move_after_the_first_chunk_take_a_second_read():
    """The first chunk swings 0-5 V, the rest 0-10 V: the final thresholds leave the band
    around the provisional ones, so the trace is read again (and the edges are right)."""
    x = pulses(100_000, 50.0, 1, 0.02, np.float64)
    x[20_000:] *= 2
    plain, once, read = both(x, 1 << 14)
    same(plain, once)
    assert read > x.size


def test_slow_edges_give_up_the_record():
    """A sine spends most of its time inside the band: the record is given up past a
    quarter of the samples and the trace read again."""
    t = np.arange(80_000)
    x = 2.5 + 2.5 * np.sin(2 * np.pi * t / 2000.0)
    band = onepass.BandRecord(1.0, 4.0, x.dtype, limit=x.size // 4)
    band.add(0, x)
    assert band.given_up
    plain, once, read = both(x, 1 << 13)
    same(plain, once)
    assert read > x.size


def test_a_spilled_record_replays_the_same(monkeypatch):
    monkeypatch.setattr(onepass, "RECORD_SPILL", 1000)
    x = pulses(300_000, 23.0, 7, 0.1, np.int16)
    plain, once, read = both(x, 1 << 15)
    same(plain, once)
    assert read <= x.size + 2


def test_undecided_float_levels_read_the_histogram_again(monkeypatch):
    """Few fine bins leave the modes in doubt: one more read for the exact histogram, the
    levels as the plain two reads give them."""
    monkeypatch.setattr(levels_module, "FINE_BINS", 8)
    x = pulses(50_000, 30.0, 2, 0.3, np.float64)
    tally = levels_module.LevelsTally(x.dtype, x.size)
    tally.add(0, x)
    assert not tally.decided
    plain, once, _ = both(x, 1 << 12)
    same(plain, once)


def test_user_thresholds_and_a_nan_are_as_before():
    x = pulses(40_000, 30.0, 4, 0.05, np.float64)
    plain, once, _ = both(x, 1 << 12, threshold=1.5, hysteresis=0.4)
    same(plain, once)
    x[30_000] = np.nan
    with pytest.raises(Exception, match="NaN or infinite"):
        scan(Channel("x", Counted(x)), chunk=1 << 12)


class Ahead(Counted):
    """A lazy trace that reads ahead (as the decompressing readers do), noting the threads
    it is read in, and damaged from sample ``bad`` on."""

    read_ahead = True

    def __init__(self, x, bad=None):
        super().__init__(x)
        self.bad, self.threads = bad, set()

    def _read(self, a, b):
        self.threads.add(threading.current_thread().name)
        if self.bad is not None and b > self.bad:
            raise InputError(f"damaged at sample {self.bad}")
        return super()._read(a, b)


def test_read_ahead_gives_the_same_chunks_edges_and_errors():
    """The next chunk is read in another thread; the chunks, the edges and where an error
    comes are those of the plain reads, and no reading thread outlives its pass."""
    x = pulses(50_000, 37.0, 4, 0.1, np.int16)
    ahead = Ahead(x)
    got = list(chunks(ahead, 4096))
    want = list(chunks(Counted(x), 4096))
    assert [a for a, _ in got] == [a for a, _ in want]
    assert all(np.array_equal(u, v) for (_, u), (_, v) in zip(got, want))
    assert ahead.threads and all(t.startswith("encspeed-read") for t in ahead.threads)
    same(scan(Channel("x", x), keep=True, chunk=4096),
         scan(Channel("x", Ahead(x)), keep=True, chunk=4096))
    seen = []
    with pytest.raises(InputError, match="damaged at sample 10000"):
        for a, _ in chunks(Ahead(x, bad=10_000), 4096):
            seen.append(a)
    assert seen == [0, 4096]  # the chunks before the damage, and then its error
    walk = chunks(Ahead(x), 4096)
    next(walk)
    walk.close()  # a pass given up part way (the first chunk's provisional levels)
    assert not [t for t in threading.enumerate() if t.name.startswith("encspeed-read")]


def test_narrow_pulses_the_guess_stride_steps_over_are_still_read_once():
    """A pulse train whose period is a multiple of the guess's stride, with pulses narrower
    than it: every 8th sample of the first chunk sees no pulse, so the provisional levels
    come from the whole chunk, and the trace is still read once, with the same edges."""
    assert onepass.GUESS_STRIDE == 8
    i = np.arange(400_000)
    x = np.where(i % 40 >= 37, 1000, 0).astype(np.int16)  # 3-sample pulses, period 40
    assert np.ptp(x[:1 << 16][::onepass.GUESS_STRIDE]) == 0
    plain, once, read = both(x, 1 << 16)
    same(plain, once)
    assert once.edges.size == 10_000 and read <= x.size + 2
