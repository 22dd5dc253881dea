"""TDMS, sigrok .sr, WAV and NumPy readers, on real logic-analyzer captures where we have them
(tests/data/sigrok, public domain from sigrok-dumps)."""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

import captures
from encspeed_cli.analysis import Settings, estimate_capture
from encspeed_cli.errors import InputError
from encspeed_cli.io import read_capture, write_capture
from encspeed_cli.pulses import choose_channel, detect

SIGROK = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "sigrok")
X = captures.trace()


def edges(cap, channel=None):
    return detect(choose_channel(cap, channel)).edges


class TestSigrok:
    def test_1mhz_clock(self):
        """A 1 MHz function-generator clock at 12 MS/s: periods of 11, 12 or 13 samples and a
        mean frequency within crystal tolerance (the README measured about -150 ppm)."""
        cap = read_capture(os.path.join(SIGROK, "1mhz_clock", "1mhz_clock_1channels.sr"))
        assert cap.fs == 12e6 and "12 MHz" in cap.fs_source and cap.n == 12_000_000
        res = estimate_capture(cap, Settings(pul=1, dt=1e-3, methods=["period", "mt"],
                                             reference="mt"))
        period = res.estimates["period"]
        assert set(np.unique(np.round(12e6 / period.speed)).astype(int)) <= {11, 12, 13}
        ppm = (res.reference.speed_rev_s / 1e6 - 1) * 1e6
        assert -300 < ppm < 0, ppm
        mt = res.estimates["mt"].speed
        assert np.all(np.abs(mt / 1e6 - 1) < 1e-3)  # 1000 periods per dt, timed to a sample

    def test_four_probes_by_name(self):
        cap = read_capture(os.path.join(SIGROK, "1mhz_clock", "1mhz_clock_4channels.sr"))
        assert [c.name for c in cap.channels] == ["1", "2", "3", "4"]
        assert choose_channel(cap).name == "1"
        assert edges(cap, "1").size == pytest.approx(999_847, abs=5)

    def test_smoothieware_step_rate_plateaus(self):
        """X and Y STEP lines of a CNC running test.gcode at 80 steps/mm: with pul = 80 the
        speed is mm/s. Commanded rates: G1 X200 Y200 F9000 moves each axis at
        150 / sqrt(2) mm/s (8485 steps/s); G1 X190 Y0 F24000 moves Y at 400 * 200 / 200.25 and X
        at 400 * 10 / 200.25 mm/s. The measured plateaus sit just below (about 0.4 %)."""
        path = os.path.join(SIGROK, "smoothieware", "smoothieware.sr")
        cap = read_capture(path)
        assert [c.name for c in cap.channels] == [str(i) for i in range(8)]
        diagonal = 150 / math.sqrt(2)
        fast = 400 / math.hypot(10, 200)
        for probe, rates in (("5", [diagonal, 10 * fast]), ("3", [diagonal, 200 * fast])):
            res = estimate_capture(cap, Settings(pul=80, dt=0.01, methods=["mt"], channel=probe,
                                                 reference="mt"))
            v = res.estimates["mt"].speed
            for rate in rates:
                plateau = v[np.abs(v / rate - 1) < 0.03]
                assert plateau.size >= 25, (probe, rate)
                assert -0.01 < np.median(plateau) / rate - 1 < 0, (probe, rate, np.median(plateau))

    def test_no_samplerate_asks_for_fs(self):
        path = os.path.join(SIGROK, "smoothieware", "smoothieware_snippet_no_samplerate.sr")
        r = subprocess.run([sys.executable, "-m", "encspeed_cli", "estimate", path, "--pul", "80",
                            "--dt", "1ms"], capture_output=True, text=True)
        assert r.returncode == 2 and "--fs" in r.stderr and r.stderr.count("\n") == 1
        cap = read_capture(path, fs=12e6)
        assert edges(cap, "5").size == edges(read_capture(path.replace("_no_samplerate", "")),
                                             "5").size

    def test_not_a_zip(self, tmp_path):
        bad = tmp_path / "x.sr"
        bad.write_bytes(b"PK not really")
        with pytest.raises(InputError, match="sigrok"):
            read_capture(str(bad))


def test_tdms_round_trip_and_rate(tmp_path):
    path = str(tmp_path / "c.tdms")
    scale = 20 / 4096
    codes = np.round(X / scale).astype(np.int16)
    write_capture(path, {"ai0": codes, "ai1": np.zeros(X.size)}, {"fs": 10_000.0, "scale": scale,
                                                                  "voltage": 7.0})
    cap = read_capture(path)
    assert [c.name for c in cap.channels] == ["encspeed/ai0", "encspeed/ai1"]
    assert cap.fs == pytest.approx(10_000.0) and "wf_increment" in cap.fs_source
    assert cap.metadata["voltage"] == 7.0
    np.testing.assert_allclose(np.asarray(cap.channels[0].raw), codes * scale)
    assert edges(cap, "encspeed/ai0").tolist() == edges(read_capture(_mat(tmp_path))).tolist()


def test_tdms_written_by_nptdms_directly(tmp_path):
    from nptdms import ChannelObject, TdmsWriter

    path = str(tmp_path / "ni.tdms")
    with TdmsWriter(path) as w:
        w.write_segment([ChannelObject("Group", "Dev1/ai0", X,
                                       properties={"wf_increment": 1e-4})])
    cap = read_capture(path)
    assert cap.fs == pytest.approx(1e4)
    assert edges(cap).tolist() == edges(read_capture(_mat(tmp_path))).tolist()


def _mat(tmp_path):
    path = str(tmp_path / "same.mat")
    write_capture(path, {"x": X}, {"fs": 1e4})
    return path


@pytest.mark.parametrize("dtype", ["int16", "float32"])
def test_wav(tmp_path, dtype):
    import scipy.io.wavfile

    path = str(tmp_path / "c.wav")
    data = (X / 10 * 32767).astype(np.int16) if dtype == "int16" else (X / 10).astype(np.float32)
    scipy.io.wavfile.write(path, 44100, np.column_stack([data, data[::-1]]))
    cap = read_capture(path)
    assert cap.fs == 44100 and [c.name for c in cap.channels] == ["ch0", "ch1"]
    assert cap.fs_source == "the WAV header"
    assert edges(cap, "ch0").tolist() == edges(read_capture(_mat(tmp_path))).tolist()


def test_npy_and_npz(tmp_path):
    npy, npz = str(tmp_path / "c.npy"), str(tmp_path / "c.npz")
    np.save(npy, X)
    with pytest.raises(InputError, match="fs=HZ"):
        read_capture(npy)
    assert edges(read_capture(npy, fs=1e4)).tolist() == edges(read_capture(_mat(tmp_path))).tolist()
    np.savez(npz, enc=X.astype(np.float32), fs=1e4, voltage=9.0)
    cap = read_capture(npz)
    assert cap.fs == 1e4 and cap.metadata["voltage"] == 9.0
    objects = str(tmp_path / "o.npy")
    np.save(objects, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    with pytest.raises(InputError, match="NumPy"):
        read_capture(objects, fs=1.0)


def test_simulate_writes_the_new_formats(tmp_path):
    for ext in (".tdms", ".wav", ".npz"):
        path = str(tmp_path / f"s_{ext[1:]}{ext}")
        r = subprocess.run([sys.executable, "-m", "encspeed_cli", "simulate", "-o", path,
                            "--speed", "5", "--duration", "0.3s"], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        cap = read_capture(path)
        assert cap.fs == 100_000.0 and cap.n == 30_000
