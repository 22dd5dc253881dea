"""Every reader. One compliance suite that every registered format joins (a capture made by
the simulator, written in each writable format, reads back with the same rate, length, edges
and estimates; and the same empty, garbage, foreign and truncated files are refused cleanly
for every format), then the layouts, sample-rate sources and real recordings of each format
(tests/data/sigrok: public-domain sigrok-dumps recordings)."""

import math
import os

import numpy as np
import pytest

import captures
from cli_run import encspeed_here
from encspeed_cli.sim import simulate as sim
from encspeed_cli.analysis.pipeline import Settings, estimate_capture
from encspeed_cli.capture.records import Channel
from encspeed_cli.errors import InputError
from encspeed_cli.io import FORMATS, HEAD_BYTES, extensions, format_for, read_capture, \
    write_capture
from encspeed_cli.signal.pulses import choose_channel, detect

SIGROK = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "sigrok")
X = captures.trace()
EXPECTED = detect(Channel("x", X)).edges

#: (format, extension) of every extension the simulator writes, and of every one it reads.
WRITTEN = [(f.name, ext) for f in FORMATS if f.writer for ext in f.extensions]
READ = [(f.name, ext) for f in FORMATS for ext in f.extensions]
#: Where a format keeps its scalars (the NumPy .npy and WAV layouts keep none but the rate).
NO_SCALARS = {".npy", ".wav"}
MODEL = sim.Model(profile="constant:7.3", duration_s=0.3, voltage_v=6.0)
#: Known gaps, kept as strict expected failures until the hostile-input issue closes them.
TRUNCATED_ACCEPTED = {".csv": "a CSV cut inside its last number still parses"}


def edges(cap, channel=None):
    return detect(choose_channel(cap, channel)).edges


def edges_of(capture):
    return detect(choose_channel(capture)).edges


@pytest.fixture(scope="module")
def simulated():
    """The capture in memory, its edges and its estimates (the reference of the suite)."""
    arrays, scalars, _ = sim.simulate(MODEL)
    channel = Channel("data", arrays["data"], gain=scalars["scale"])
    cap = sim_capture(channel, scalars["fs"])
    return detect(channel).edges, estimate_capture(cap, SETTINGS).rows


SETTINGS = Settings(pul=160, dt=1e-3, reference_dt=0.1)


def sim_capture(channel, fs):
    from encspeed_cli.capture.records import Capture

    return Capture("memory", [channel], fs=fs)


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """The simulated capture written once in every writable format: extension -> path."""
    folder = tmp_path_factory.mktemp("formats")
    out = {}
    for _, ext in WRITTEN:
        out[ext] = str(folder / f"c{ext}")
        sim.write(out[ext], MODEL)
    out["v7.3"] = str(folder / "v73.mat")
    sim.write(out["v7.3"], MODEL, mat_version="7.3")
    return out


class TestEveryFormat:
    """The compliance suite: a format joins it by being registered in ``io.FORMATS``."""

    @pytest.mark.parametrize("name,ext", WRITTEN)
    def test_round_trip_of_a_simulated_capture(self, written, simulated, name, ext):
        cap = read_capture(written[ext], fs=MODEL.fs_hz if ext == ".npy" else None)
        want_edges, want_rows = simulated
        assert cap.fs == MODEL.fs_hz and cap.n == round(MODEL.duration_s * MODEL.fs_hz)
        assert len(cap.channels) == 1
        if ext not in NO_SCALARS:
            assert cap.metadata["voltage"] == 6.0
        assert edges_of(cap).tolist() == want_edges.tolist()
        rows = estimate_capture(cap, SETTINGS).rows
        assert [r["count"] for r in rows] == [r["count"] for r in want_rows]
        for got, want in zip(rows, want_rows):  # volts in text or scaled: the same speeds
            assert got["mean_rev_s"] == pytest.approx(want["mean_rev_s"], rel=1e-12)

    @pytest.mark.parametrize("name,ext", WRITTEN)
    def test_signature_matches_what_is_written(self, written, name, ext):
        head = open(written[ext], "rb").read(HEAD_BYTES)
        assert format_for(written[ext]).name == name and format_for(written[ext]).matches(head)

    @pytest.mark.parametrize("name,ext", READ)
    @pytest.mark.parametrize("content", ["empty", "garbage", "text", "foreign"])
    def test_bad_files_are_refused_cleanly(self, tmp_path, written, name, ext, content):
        path = tmp_path / f"bad{ext}"
        other = written[".tdms" if ext != ".tdms" else ".h5"]
        data = {"empty": b"", "garbage": np.random.default_rng(1).bytes(3000),
                "text": b"hello, world\n" * 50, "foreign": open(other, "rb").read()}[content]
        path.write_bytes(data)
        if content == "text" and ext == ".csv":
            with pytest.raises(InputError, match="not all numeric"):
                read_capture(str(path))
            return
        with pytest.raises(InputError) as info:
            read_capture(str(path), fs=1000.0)
        if content == "foreign":  # the signature names what it really is
            assert "look like" in str(info.value)

    @pytest.mark.parametrize("name,ext", WRITTEN + [("sigrok", ".sr")])
    def test_truncated_files_are_refused(self, tmp_path, written, name, ext, request):
        if ext in TRUNCATED_ACCEPTED:
            request.applymarker(pytest.mark.xfail(strict=True, reason=TRUNCATED_ACCEPTED[ext]))
        source = written.get(ext) or os.path.join(SIGROK, "smoothieware", "smoothieware_snippet.sr")
        blob = open(source, "rb").read()
        path = tmp_path / f"cut{ext}"
        path.write_bytes(blob[: len(blob) // 2])
        with pytest.raises(InputError):
            read_capture(str(path), fs=MODEL.fs_hz if ext == ".npy" else None)

    @pytest.mark.parametrize("key", [ext for _, ext in WRITTEN] + ["v7.3", ".sr"])
    def test_damaged_files_give_input_errors(self, tmp_path, written, key):
        """Seeded damage (bytes flipped, cut, overwritten near the header): a reader raises
        InputError or reads; a library exception escaping a reader is a defect. The readers
        catch a narrow tuple of what their libraries raise (io.common.CORRUPT and a few
        more each); this is what keeps that tuple honest."""
        import warnings

        source = written.get(key) or os.path.join(SIGROK, "smoothieware", "smoothieware_snippet.sr")
        ext = ".mat" if key == "v7.3" else key
        blob = bytearray(open(source, "rb").read())
        rng = np.random.default_rng(sum(map(ord, key)))
        for i in range(45):
            b = bytearray(blob)
            if i % 3 == 0:
                for j in rng.integers(0, len(b), rng.integers(1, 20)):
                    b[j] = rng.integers(0, 256)
            elif i % 3 == 1:
                b = b[: rng.integers(1, len(b))]
            else:
                j = int(rng.integers(0, min(len(b), 2048)))
                b[j:j + 8] = rng.bytes(8)
            path = tmp_path / f"d{i}{ext}"
            path.write_bytes(bytes(b))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    read_capture(str(path), fs=MODEL.fs_hz if ext == ".npy" else None)
                except InputError:
                    pass

    def test_registry_is_the_one_list(self):
        assert extensions() == [ext for f in FORMATS for ext in f.extensions]
        assert len(set(extensions())) == len(extensions())
        assert [f.name for f in FORMATS if not f.writer] == ["sigrok"]
        from encspeed_cli.cli import cli

        assert all(ext in cli.help for ext in extensions())  # the help lists every format


@pytest.mark.parametrize("kind", sorted(captures.FOREIGN))
def test_foreign_layouts_give_the_same_edges(tmp_path, kind):
    path = str(tmp_path / f"cap{captures.FOREIGN[kind]}")
    captures.write_foreign(path, kind, X)
    # a headerless CSV has nowhere to keep its rate: the user gives it
    cap = read_capture(path, fs=captures.FS if kind == "csv-semicolon-noheader" else None)
    assert cap.fs == pytest.approx(captures.FS)
    assert cap.n == X.size
    got = edges_of(cap)
    # float32, 5-decimal text and 12-bit codes move no edge of a 5 V train with 50 mV noise
    assert got.tolist() == EXPECTED.tolist()


@pytest.mark.parametrize("ext,extra", [(".mat", {}), (".mat", {"version": "7.3"}), (".csv", {}),
                                       (".h5", {}), (".hdf5", {})])
@pytest.mark.parametrize("dtype", ["float64", "float32", "int16"])
def test_writers_round_trip(tmp_path, ext, extra, dtype):
    scale = 20 / 4096
    data = np.round(X / scale).astype(np.int16) if dtype == "int16" else X.astype(dtype)
    scalars = {"fs": captures.FS, "voltage": 7.0}
    if dtype == "int16":
        scalars["scale"] = scale
    path = str(tmp_path / f"c{ext}")
    write_capture(path, {"data": data}, scalars, {"t": np.arange(3.0), "speed_rev_s": np.ones(3)},
                  **extra)
    cap = read_capture(path)
    assert [c.name for c in cap.channels] == ["data"]
    assert cap.fs == captures.FS and cap.metadata["voltage"] == 7.0
    if ext != ".csv":
        assert cap.channels[0].raw.dtype == data.dtype  # native dtype kept
        np.testing.assert_array_equal(cap.channels[0].raw, data)
        assert cap.metadata["truth"]["speed_rev_s"].tolist() == [1, 1, 1]
    assert edges_of(cap).tolist() == EXPECTED.tolist()


def test_mat_v73_is_column_major(tmp_path):
    path = str(tmp_path / "m.mat")
    write_capture(path, {"two": np.column_stack([X, 5 - X])}, {"fs": 1000.0}, version="7.3")
    cap = read_capture(path)
    assert [c.name for c in cap.channels] == ["two[0]", "two[1]"]
    np.testing.assert_array_equal(cap.channels[1].raw, 5 - X)


def test_rate_precedence_and_missing(tmp_path):
    path = str(tmp_path / "c.csv")
    np.savetxt(path, X[:1000], fmt="%.4f")
    with pytest.raises(InputError, match="fs=HZ"):
        read_capture(path)
    assert read_capture(path, fs=123.0).fs_source == "--fs"
    assert read_capture(path, ts=1e-3).fs == pytest.approx(1000.0)
    path2 = str(tmp_path / "c2.mat")
    captures.write_foreign(path2, "mat-time", X)
    cap = read_capture(path2)
    assert cap.fs == captures.FS and "time vector" in cap.fs_source
    assert read_capture(path2, fs=50.0).fs == 50.0  # the user wins over the file


def test_non_uniform_time_refused(tmp_path):
    t = np.cumsum(np.r_[0, np.full(999, 1e-4)])
    t[500:] += 5e-5
    path = str(tmp_path / "t.csv")
    np.savetxt(path, np.column_stack([t, X[:1000]]), delimiter=",", header="t,x", comments="")
    with pytest.raises(InputError, match="not uniform"):
        read_capture(path)


@pytest.mark.parametrize("content,match", [
    (b"", "empty"),
    (b"MATLAB 5.0 MAT-file garbage" + bytes(200), "not a readable MAT-file"),
])
def test_bad_mat(tmp_path, content, match):
    path = tmp_path / "bad.mat"
    path.write_bytes(content)
    with pytest.raises(InputError, match=match):
        read_capture(str(path))


def test_no_numeric_trace(tmp_path):
    import scipy.io

    path = str(tmp_path / "s.mat")
    scipy.io.savemat(path, {"name": "hello", "fs": 100.0})
    with pytest.raises(InputError, match="no numeric trace"):
        read_capture(path)


def test_unknown_extension_and_missing_file(tmp_path):
    with pytest.raises(InputError, match="unknown capture extension"):
        read_capture(str(tmp_path / "x.bin"))
    with pytest.raises(InputError, match="no such file"):
        read_capture(str(tmp_path / "x.mat"))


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
        r = encspeed_here("estimate", path, "--pul", "80", "--dt", "1ms")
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


def test_a_time_vector_is_checked_across_its_pieces(monkeypatch):
    """rate_from_time reads a time vector in pieces (small copies, flat memory): a step that
    is not uniform is found even where two pieces meet, and a uniform one gives its rate."""
    from encspeed_cli.io import common

    monkeypatch.setattr(common, "TIME_CHUNK", 10)
    t = np.arange(100) * 1e-3
    assert common.rate_from_time("x", "time", t) == 1000.0
    bad = t.copy()
    bad[10:] += 0.5e-3  # the jump sits between the first and the second piece
    with pytest.raises(InputError, match="not uniform"):
        common.rate_from_time("x", "time", bad)
