"""Absolute Gray-code encoders (``--gray``): sigrok's synthetic 8-bit Gray captures decoded
against an independent decode of their raw logic samples, invalid transitions counted, the
bank found by ``info``, and bad input refused with one ``error:`` line."""

import csv
import os
import zipfile

import numpy as np
import pytest

from cli_run import ROOT, encspeed, encspeed_here
from encspeed_cli.analysis.pipeline import estimate_capture
from encspeed_cli.capture.records import Capture, Channel
from encspeed_cli.decode.direction import Direction
from encspeed_cli.decode.gray import GrayDecoder, gray_to_binary, scan_gray
from encspeed_cli.io import read_capture
from encspeed_cli.analysis.settings import Settings

DATA = os.path.join(ROOT, "tests", "data", "sigrok", "graycode")
RAMP, SINE = (os.path.join(DATA, f"graycode-{n}.sr") for n in ("ramp", "sin"))
LINES = ",".join(str(i) for i in range(8))


def raw_positions(path: str) -> np.ndarray:
    """The unwrapped position at every sample, decoded here from the archive's own bytes:
    one byte a sample, probe k in bit k; Gray to binary by the running exclusive or of the
    bits from the top; each change taken modulo 256 into -128 .. 127."""
    with zipfile.ZipFile(path) as z:
        data = b"".join(z.read(n) for n in sorted(z.namelist()) if n.startswith("logic-1"))
    code = np.frombuffer(data, np.uint8).astype(np.int64)
    value = np.zeros_like(code)
    for bit in range(7, -1, -1):  # b7 = g7, b_k = b_(k+1) xor g_k
        above = (value >> (bit + 1)) & 1
        value |= (((code >> bit) & 1) ^ above) << bit
    step = (np.diff(value) + 128) % 256 - 128
    assert np.all(np.abs(step) <= 1), "the capture's code never jumps"
    return np.concatenate([[value[0]], value[0] + np.cumsum(step)])


def decoded(path: str):
    """encspeed's steps of a capture: (samples, signs, the gray report)."""
    cap = read_capture(path)
    direction = Direction()
    pulses = scan_gray([cap.channel(str(i)) for i in range(8)], direction=direction,
                       keep=True, fs=cap.fs)
    return pulses.edges, direction.signs_at(pulses.edges), pulses.gray


@pytest.mark.parametrize("path", [RAMP, SINE])
def test_the_position_is_the_raw_decode_at_every_sample(path):
    truth = raw_positions(path)
    edges, signs, report = decoded(path)
    moved = np.flatnonzero(np.diff(truth)) + 1  # the samples at which the position changed
    assert np.array_equal(edges, moved)
    assert np.array_equal(signs, np.diff(truth)[moved - 1])
    position = np.zeros(truth.size, np.int64)
    np.add.at(position, edges, signs.astype(np.int64))
    assert np.array_equal(truth[0] + np.cumsum(position), truth)  # every one of the samples
    assert report["invalid_transitions"] == 0
    assert report["position_steps"] == truth[-1] - truth[0]
    assert (report["start_position"], report["end_position"]) == (truth[0] % 256,
                                                                  truth[-1] % 256)
    assert report["bits"] == 8 and report["positions_per_turn"] == 256


def test_the_sine_reverses_at_its_turning_points_and_comes_back():
    truth = raw_positions(SINE)
    edges, signs, report = decoded(SINE)
    turns = edges[1:][signs[1:] != signs[:-1]]
    assert report["reversals"] == turns.size == 4
    # each reversal is the first step after an extreme of the raw position: 254 and 0
    for t in turns:
        before = truth[:t]
        assert truth[t - 1] in (truth.max(), truth.min()) and before[-1] == truth[t - 1]
    assert sorted(set(truth[turns - 1].tolist())) == [int(truth.min()), int(truth.max())]
    assert report["position_steps"] == 0 and report["steps_forward"] == 508


def test_the_position_file_is_the_raw_decode_at_every_tick(tmp_path):
    truth = raw_positions(SINE)
    out = tmp_path / "p.csv"
    r = encspeed_here("estimate", SINE, "--gray", LINES, "--dt", "1ms", "--method", "mt",
                      "--position", out)
    assert r.returncode == 0, r.stderr
    assert "0 invalid transitions" in r.stdout and "4 reversals" in r.stdout
    with open(out) as f:
        rows = list(csv.DictReader(f))
    ticks = np.arange(1, len(rows) + 1) * 1000  # dt = 1000 samples: the steps before each
    counts = np.array([int(row["position_counts"]) for row in rows])
    assert len(rows) == 2000 and np.array_equal(counts, truth[ticks - 1] - truth[0])


def test_the_sine_nets_no_motion_and_the_ramp_its_turns():
    settings = Settings(pul=None, dt=0.01, gray=tuple(LINES.split(",")), methods="mt")
    assert settings.pul == 256 and settings.signed and settings.edge_angle == 1 / 256
    sine = estimate_capture(SINE, settings)
    assert sine.pulses.gray["position_steps"] == 0
    assert abs(sine.reference.speed_rev_s) < 0.01  # its mean, rev/s: the bit-0 read was 2.14
    ramp = estimate_capture(RAMP, settings)
    assert ramp.pulses.gray["position_steps"] == 12732 and ramp.reference.speed_rev_s > 80


def _lines(codes: np.ndarray, bits: int) -> Capture:
    return Capture("synthetic", [Channel(f"b{k}", ((codes >> k) & 1).astype(np.uint8))
                                 for k in range(bits)], fs=1000.0)


def test_two_bits_flipped_at_once_are_counted_not_stepped():
    positions = np.repeat(np.arange(40) % 16, 50)  # 4 bits, two turns and a half, forward
    gray = positions ^ (positions >> 1)
    gray[1010] ^= 0b0110  # at sample 1010 two lines flip together (and back at 1011)
    cap = _lines(gray, 4)
    direction = Direction()
    pulses = scan_gray(cap.channels, direction=direction, keep=True, fs=cap.fs)
    report = pulses.gray
    assert report["invalid_transitions"] == 2 and report["invalid_at_s"] == [1.01, 1.011]
    assert pulses.count == 39  # every step, none taken at the flip and back
    assert report["position_steps"] == 39 and report["steps_backward"] == 0
    assert report["reversals"] == 0
    gray[1010] ^= 0b0110
    gray[1000] ^= 0b0110  # on the sample of a step: that step is lost, not guessed
    lost = scan_gray(_lines(gray, 4).channels, fs=1000.0).gray
    assert lost["invalid_transitions"] == 2 and lost["position_steps"] == 38


def test_a_sweep_reads_the_code_lines_and_records_them(tmp_path):
    rows = tmp_path / "rows.csv"
    r = encspeed_here("sweep", DATA, "--gray", LINES, "--dt", "10ms", "--method", "mt", "-o", rows,
                      "--jobs", "1")
    assert r.returncode == 0, r.stderr
    import json

    with open(rows) as f:
        found = {os.path.basename(row["capture"]): row for row in csv.DictReader(f)}
    assert sorted(found) == ["graycode-ramp.sr", "graycode-sin.sr"]
    assert found["graycode-sin.sr"]["edges"] == "1016"
    recorded = json.load(open(f"{rows}.settings.json"))["settings"]
    assert recorded["gray"] == LINES.split(",") and recorded["pul"] == 256


def test_a_binary_code_and_the_chunks():
    positions = np.concatenate([np.arange(0, 300), np.arange(300, 100, -1)]).repeat(7) % 256
    cap = _lines(positions, 8)
    whole = scan_gray(cap.channels, binary=True, keep=True, fs=cap.fs)
    parts = scan_gray(cap.channels, binary=True, keep=True, fs=cap.fs, chunk=333)
    assert np.array_equal(whole.edges, parts.edges)
    assert whole.gray["invalid_transitions"] == 0 and whole.gray["reversals"] == 1
    assert whole.gray["position_steps"] == 101 and whole.gray["code"] == "binary"
    # read as Gray, a binary count's carries jump: invalid
    assert scan_gray(cap.channels, fs=cap.fs).gray["invalid_transitions"] > 0


def test_gray_to_binary_inverts_the_reflected_code():
    n = np.arange(1 << 16)
    assert np.array_equal(gray_to_binary(n ^ (n >> 1)), n)
    top = np.array([(1 << 24) - 1])
    assert gray_to_binary(top ^ (top >> 1))[0] == top[0]
    decoder = GrayDecoder([True, False, False])  # gray 001: position 1
    assert decoder.value == 1


def test_info_suggests_the_bank_with_its_rule():
    for path in (RAMP, SINE):
        r = encspeed_here("info", path, "--format", "json")
        assert r.returncode == 0, r.stderr
        import json

        doc = json.loads(r.stdout)
        banks = [p for p in doc["pairs"] if p["kind"] == "gray"]
        assert [b["channels"] for b in banks] == [LINES.split(",")]
        assert not [p for p in doc["pairs"] if p["kind"] == "quadrature"]
        assert "half as often" in banks[0]["why"] or "0.33 .. 0.67" in banks[0]["why"]
    r = encspeed_here("info", RAMP)
    assert f"--gray {LINES}?" in r.stdout and "--quadrature" not in r.stdout


def test_info_finds_no_bank_in_a_quadrature_pair():
    path = os.path.join(ROOT, "tests", "data", "sigrok", "avago_adns_2051",
                        "avago_adns_2051_move_mouse_left_right.sr")
    r = encspeed_here("info", path)
    assert "--gray" not in r.stdout and "--quadrature x4 --channel-a XA" in r.stdout


@pytest.fixture(scope="module")
def analog(tmp_path_factory):
    path = tmp_path_factory.mktemp("analog") / "ab.mat"
    r = encspeed_here("simulate", "--quadrature", "--speed", "2", "--duration", "0.2s", "-o", path)
    assert r.returncode == 0, r.stderr
    return path


@pytest.mark.parametrize("args, says", [
    ((SINE, "--gray", "0"), "error: --gray needs at least two code lines"),
    ((SINE, "--gray", "0,1,1"), "error: --gray names line '1' twice"),
    ((SINE, "--gray", "0,1,2,-8"), "names channel '0' twice (by name and by index)"),
    ((SINE, "--gray", ",".join(map(str, range(25)))), "error: --gray takes at most 24"),
    ((SINE, "--gray", "0,1,"), "error: --gray '0,1,' has an empty item"),
    ((SINE, "--gray", "0,9"), "no channel '9'"),
    ((SINE, "--gray-binary", "--pul", "256"), "error: --gray-binary is for code lines"),
    ((SINE, "--gray", LINES, "--quadrature", "x4"), "error: --gray excludes --quadrature"),
])
def test_bad_code_lines_are_one_error_line(args, says):
    r = encspeed_here("estimate", *args, "--dt", "10ms")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith("error: ")
    assert says in r.stderr


def test_an_analog_trace_is_no_code_line(analog):
    r = encspeed_here("estimate", analog, "--gray", "A,B", "--dt", "10ms")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines() == [
        "error: channel 'A' is not a logic line: its samples take more than two values (an "
        "analog trace?); --gray reads code lines recorded as two levels, by a logic analyser"]


def test_pul_stays_required_without_gray():
    r = encspeed_here("estimate", SINE, "--dt", "10ms")
    assert r.returncode == 2 and "Missing option '--pul'" in r.stderr
    r = encspeed_here("estimate", SINE, "--dt", "10ms", "--gray", LINES, "--pul", "128",
                      "--format", "json")
    assert r.returncode == 0, r.stderr
    import json

    doc = json.loads(r.stdout)
    assert doc["pul"] == 128 and doc["gray"]["positions_per_turn"] == 256
