"""A lazy trace that reads into buffers (``Column.reads_into``) hands out each chunk in one
of two buffers used in turn. Every consumer in the package must be done with a chunk when it
asks for the next: a Poisoned column overwrites each chunk with a wrong value the moment the
next is handed out (the contract at its strictest), and every scan, level, quadrature and
step/direction result, with the options that keep samples, is still the in-memory one."""

import numpy as np
import pytest

import captures
from encspeed_cli.capture import columns as capture_module
from encspeed_cli.sim import simulate as sim
from encspeed_cli.analysis.pipeline import estimate_capture
from encspeed_cli.capture.columns import Column, chunks
from encspeed_cli.capture.records import Capture, Channel
from encspeed_cli.estimators import METHODS
from encspeed_cli.analysis.settings import Settings


class Poisoned(Column):
    """``x`` read into the buffers :meth:`Column.chunks` gives, each chunk overwritten with
    ``poison`` when the next is handed out (without read-ahead: with it, the read of the
    next but one is already writing the buffer)."""

    reads_into = True

    def __init__(self, x, ahead: bool, poison):
        self.x, self.n, self.dtype = x, x.size, x.dtype
        self.read_ahead, self.poison, self.into = ahead, poison, 0

    def _read(self, a, b):
        return self.x[a:b].copy()

    def _read_into(self, a, b, out):
        out[:b - a] = self.x[a:b]
        self.into += 1
        return out[:b - a]

    def chunks(self, size):
        last = None
        for a, x in super().chunks(size):
            if last is not None and not self.read_ahead:
                last.fill(self.poison)
            yield a, x
            last = x


def poisoned(cap, ahead):
    """``cap`` with every trace a Poisoned column (a code far outside the trace)."""
    channels = []
    for c in cap.channels:
        x = np.asarray(c.raw)
        poison = np.iinfo(x.dtype).max if x.dtype.kind in "iu" else 1e6
        channels.append(Channel(c.name, Poisoned(x, ahead, poison), c.gain, c.offset))
    return Capture(cap.path, channels, cap.fs, cap.fs_source, dict(cap.metadata))


def same_result(a, b):
    assert a.rows == b.rows
    assert a.pulses.count == b.pulses.count
    for m in a.estimates:
        assert a.estimates[m].speed.tolist() == b.estimates[m].speed.tolist(), m


def single():
    x = captures.trace(30_000, period=61.7, noise=0.4)
    x[np.random.default_rng(1).integers(0, x.size, 40)] += 5.0  # one-sample glitches
    codes = np.round(x / (20 / 4096)).astype(np.int16)
    return Capture("one", [Channel("enc", codes, gain=20 / 4096)], fs=10_000.0)


def quadrature():
    model = sim.Model(profile="sine:0:8:0.5", duration_s=2.0, quadrature=True)
    arrays, scalars, _ = sim.simulate_quadrature(model)
    return Capture("q", [Channel(n, arrays[n], gain=scalars["scale"]) for n in "ABZ"],
                   fs=scalars["fs"])


def step_dir():
    i = np.arange(40_000)
    step = np.where((i % 50) < 20, 5.0, 0.0)
    direction = np.where((i // 9000) % 2 == 0, 5.0, 0.0)
    return Capture("sd", [Channel("STEP", step), Channel("DIR", direction)], fs=50_000.0)


CASES = {
    "plain": (single, dict(pul=16, dt=0.005, reference_dt=0.5)),
    "glitches, both edges, repair": (single, dict(pul=32, dt=0.005, edge="both",
                                                   min_pulse=3e-4, repair_missing=True)),
    "sub-sample crossings": (single, dict(pul=16, dt=0.005, subsample=True)),
    "quadrature x4": (quadrature, dict(pul=160, dt=5e-3, quadrature="x4", reference="mt",
                                       min_pulse=2e-5)),
    "step/direction": (step_dir, dict(pul=100, dt=0.01, step_dir=("STEP", "DIR"))),
}


@pytest.mark.parametrize("ahead", [False, True])
@pytest.mark.parametrize("case", list(CASES))
def test_every_consumer_is_done_with_a_chunk_when_it_asks_for_the_next(monkeypatch, case,
                                                                        ahead):
    make, options = CASES[case]
    cap = make()
    settings = Settings(**options, methods=list(METHODS))
    whole = estimate_capture(cap, settings)
    monkeypatch.setattr(capture_module, "CHUNK", 1111)
    lazy = poisoned(cap, ahead)
    same_result(estimate_capture(lazy, settings), whole)
    assert all(c.raw.into > 2 for c in lazy.channels)  # read into the buffers, chunk by chunk


def test_a_consumer_that_keeps_a_chunk_sees_another_chunks_samples():
    """The poison bites: chunks kept past the next are not the trace (so the test above
    would see a consumer that keeps one)."""
    x = np.arange(10_000, dtype=np.int16)
    kept = [piece for _, piece in chunks(Poisoned(x, False, -1), 1000)]
    assert not np.array_equal(np.concatenate(kept), x)
    copied = [piece.copy() for _, piece in chunks(Poisoned(x, False, -1), 1000)]
    assert np.array_equal(np.concatenate(copied), x)
