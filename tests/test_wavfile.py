"""The standard-library WAV reader: what scipy.io.wavfile reads, read alike (eagerly and
lazily), and a damaged header or a cut file refused with what is wrong."""

import struct

import numpy as np
import pytest
import scipy.io.wavfile

from encspeed_cli.errors import InputError
from encspeed_cli.io import common
from encspeed_cli.io.wavfile import read_wav

RNG = np.random.default_rng(0)
DATA = {"int16 stereo": RNG.integers(-30000, 30000, (5000, 2)).astype(np.int16),
        "uint8": RNG.integers(0, 255, 5000).astype(np.uint8),
        "int32 x3": RNG.integers(-2 ** 31, 2 ** 31 - 1, (5000, 3)).astype(np.int32),
        "float32": RNG.normal(size=5000).astype(np.float32),
        "float64 stereo": RNG.normal(size=(5000, 2)),
        "int16 x5": RNG.integers(-30000, 30000, (5000, 5)).astype(np.int16)}


def _wav(fmt=1, channels=1, rate=8000, bits=16, align=None, data=b"", size=None):
    align = channels * bits // 8 if align is None else align
    body = (b"fmt " + struct.pack("<IHHIIHH", 16, fmt, channels, rate, rate * align, align,
                                  bits) + b"data" + struct.pack("<I", len(data) if size is None
                                                                else size) + data)
    return b"RIFF" + struct.pack("<I", 4 + len(body)) + b"WAVE" + body


def _same(path):
    rate, want = scipy.io.wavfile.read(path)
    want = want.reshape(want.shape[0], -1)
    capture = read_wav(str(path))
    got = np.column_stack([np.asarray(c.raw) for c in capture.channels])
    assert capture.fs == rate and got.dtype == want.dtype and np.array_equal(got, want)
    return capture


@pytest.mark.parametrize("lazy", [False, True])
@pytest.mark.parametrize("name", list(DATA))
def test_reads_what_scipy_reads(tmp_path, monkeypatch, name, lazy):
    path = tmp_path / "x.wav"
    scipy.io.wavfile.write(path, 44100, DATA[name])
    monkeypatch.setattr(common, "EAGER_LIMIT", 10 if lazy else 1 << 24)
    capture = _same(path)
    assert isinstance(capture.channels[0].raw, np.ndarray) != lazy


def test_24_bit_is_left_justified_as_scipy_reads_it(tmp_path):
    x = RNG.integers(-2 ** 23, 2 ** 23, 3000).astype("<i4")
    path = tmp_path / "24.wav"
    path.write_bytes(_wav(bits=24, data=np.frombuffer(x.tobytes(), np.uint8)
                          .reshape(-1, 4)[:, :3].tobytes()))
    capture = _same(path)
    assert np.array_equal(np.asarray(capture.channels[0].raw) >> 8, x)


@pytest.mark.parametrize("blob,says", [
    (_wav(fmt=99, data=bytes(100)), "format 99"),
    (_wav(bits=12, align=2, data=bytes(100)), "12-bit"),
    (_wav(channels=0, align=2, data=bytes(100)), "0 channels"),
    (_wav(align=4, data=bytes(100)), "a damaged header"),
    (_wav(rate=0, data=bytes(100)), "0 Hz"),
    (_wav(data=bytes(100), size=1 << 31), "truncated"),
    (_wav(data=bytes(101)), "inside a frame"),
    (_wav(data=bytes(100))[:20], "no data chunk"),
    (_wav(data=bytes(100))[:44], "truncated"),
])
def test_a_damaged_header_or_a_cut_file_is_refused(tmp_path, blob, says):
    path = tmp_path / "bad.wav"
    path.write_bytes(blob)
    with pytest.raises(InputError, match=says):
        read_wav(str(path))
