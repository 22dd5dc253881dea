"""``--per UNIT``: pulses per mm (a linear axis), um, in or deg. Real runs: the numbers are
the same as without it, the tables and the moves say mm/s and mm, the files say ``per``."""

import csv
import json
import os

import pytest

from cli_run import ROOT, SAMPLE, encspeed, encspeed_here

GRBL = os.path.join(ROOT, "tests", "data", "sigrok", "grbl_cnc", "grbl_cnc_2.sr")
CAPTURE = os.path.join(SAMPLE, "capture_12V.mat")
RUN = ("estimate", GRBL, "--pul", 80, "--dt", "10ms")


def _ok(*args):
    r = encspeed_here(*args)
    assert r.returncode == 0, r.stderr
    return r


@pytest.fixture(scope="module")
def grbl(tmp_path_factory):
    """The CNC capture with --per mm: its table, JSON and moves CSV, and the JSON without."""
    tmp = tmp_path_factory.mktemp("grbl")
    table = _ok(*RUN, "--per", "mm", "--moves", tmp / "moves.csv").stdout
    doc = json.loads(_ok(*RUN, "--per", "mm", "--format", "json").stdout)
    plain = json.loads(_ok(*RUN, "--format", "json").stdout)
    return table, doc, plain, (tmp / "moves.csv").read_text()


def test_the_table_and_the_moves_speak_mm(grbl):
    table = grbl[0]
    assert "pul 80 per mm" in table and "omega_lim 1.25 mm/s" in table
    assert "mean mm/s" in table and "rev" not in table.replace("reversal", "")
    assert "move 1  2.2004 .. 5.5665 s  108.713 mm" in table
    assert "move 4  93.5764 .. 96.4477 s  130.65 mm" in table
    assert "plateau 34.0152 mm/s" in table


def test_the_json_has_per_and_the_same_numbers(grbl):
    _, doc, plain, _ = grbl
    assert doc.pop("per") == "mm" and "per" not in plain
    assert list(doc) == list(plain) and doc == plain  # only per was added
    assert [round(m["distance_rev"], 4) for m in doc["moves"]] == [108.7125, 0.2625, 22.2,
                                                                   130.65]


def test_the_moves_csv_says_per_on_its_first_line(grbl):
    lines = grbl[3].splitlines()
    assert lines[0] == "# per = mm" and lines[1].startswith("kind,number,start_s")
    rows = list(csv.DictReader(lines[1:]))
    assert abs(float(rows[0]["distance_rev"]) - 108.7125) < 1e-9


def test_mm_per_min_is_60_times_mm_per_s(tmp_path):
    per_s = _ok(*RUN, "--per", "mm", "--method", "mt").stdout
    per_min = _ok(*RUN, "--per", "mm", "--method", "mt", "--units", "mm/min").stdout
    assert "peak 34.05 mm/s" in per_s and "peak 2043 mm/min" in per_min
    assert "omega_lim 75 mm/min" in per_min and "108.713 mm" in per_min


@pytest.mark.parametrize("units", ["rpm", "rad/s", "rev/s"])
def test_an_angle_speed_is_refused_for_a_length(units):
    r = encspeed_here(*RUN, "--per", "mm", "--units", units)
    assert r.returncode == 2 and r.stdout == "" and "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert lines == [f"error: --units {units} is not a speed in mm (--per mm): use mm/s, "
                     f"mm/min, um/s, um/min, in/s or in/min"]


def test_a_length_speed_is_refused_for_revolutions():
    r = encspeed_here("estimate", CAPTURE, "--pul", 160, "--dt", "1ms", "--units", "mm/s")
    assert r.returncode == 2 and r.stderr.startswith("error: --units mm/s is not a speed in "
                                                     "rev (--per rev): use rev/s, rpm")


def _mean(table: str, method: str) -> float:
    line = next(line for line in table.splitlines() if line.startswith(method + " "))
    return float(line.split("│")[2])  # method, estimates, mean


def test_degrees(tmp_path):
    """--per deg relabels (the same numbers, deg/s), and deg/s is 360 times rev/s."""
    args = ("estimate", CAPTURE, "--pul", 160, "--dt", "1ms", "--method", "mt")
    deg = _ok(*args, "--per", "deg").stdout
    deg_as_rev = _ok(*args, "--per", "deg", "--units", "rev/s").stdout
    rev = _ok(*args).stdout
    rev_as_deg = _ok(*args, "--units", "deg/s").stdout
    assert "mean deg/s" in deg and "over 141 deg" in deg and "mean rev/s" in rev
    assert _mean(deg, "mt") == _mean(rev, "mt")  # the same numbers, relabelled
    assert _mean(deg, "mt") == pytest.approx(360 * _mean(deg_as_rev, "mt"), rel=1e-5)
    assert _mean(rev_as_deg, "mt") == pytest.approx(360 * _mean(rev, "mt"), rel=1e-5)


def test_min_speed_and_a_speed_reference_are_in_per_units():
    args = ("estimate", CAPTURE, "--pul", 160, "--dt", "1ms", "--method", "mt",
            "--reference", "14", "--min-speed", "0.5", "--format", "json")
    plain, mm = (json.loads(_ok(*args, *more).stdout) for more in ((), ("--per", "mm")))
    assert mm.pop("per") == "mm" and mm == plain
    assert mm["reference"]["speed_rev_s"] == 14 and mm["zero_speed"]["min_speed_rev_s"] == 0.5


def test_the_series_and_position_files_say_per(tmp_path):
    _ok("estimate", GRBL, "--pul", 80, "--dt", "100ms", "--per", "mm", "--method", "mt",
        "--step-dir", "STEP (Y axis),TX", "--series", tmp_path / "s.csv",
        "--position", tmp_path / "p.csv")
    series = (tmp_path / "s.csv").read_text().splitlines()
    position = (tmp_path / "p.csv").read_text().splitlines()
    assert series[0] == position[0] == "# per = mm"
    assert series[1].startswith("method,time_s,speed_rev_s")
    assert position[1] == "time_s,position_counts,position_rev,signed"


def test_a_csv_reference_in_mm_per_min(tmp_path):
    ref = tmp_path / "ref.csv"
    ref.write_text("# per = mm\ntime_s,speed (mm/min)\n0,852\n10,852\n")
    args = ("estimate", CAPTURE, "--pul", 160, "--dt", "1ms", "--method", "mt", "--format",
            "json", "--reference", ref)
    doc = json.loads(_ok(*args, "--per", "mm").stdout)
    assert doc["reference"]["speed_rev_s"] == pytest.approx(14.2)
    r = encspeed_here(*args)  # mm/min against revolutions
    assert r.returncode == 2 and "is in mm/min, not a speed in rev" in r.stderr


def test_a_sweep_records_per_and_refuses_a_resume_with_another(tmp_path):
    rows = tmp_path / "rows.csv"
    sweep = ("sweep", CAPTURE, "--pul", 160, "--dt", "1ms", "--method", "mt", "--jobs", 1,
             "-o", rows)
    _ok(*sweep, "--per", "mm", "--plot", tmp_path / "f.png")
    side = json.loads((tmp_path / "rows.csv.settings.json").read_text())
    assert side["settings"]["per"] == "mm"
    table = list(csv.DictReader(rows.open()))
    assert [r["per"] for r in table] == ["mm"]
    r = encspeed_here(*sweep, "--resume")
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        "error: cannot resume rows.csv: --per rev here, mm in rows.csv (resume with the "
        "settings of rows.csv, or start again with --force and no --resume)"]
    again = _ok(*sweep, "--per", "mm", "--resume")
    assert "1 captures resumed" in again.stderr
    assert list(csv.DictReader(rows.open())) == table


def test_bounds_and_info_speak_the_unit():
    b = _ok("bounds", "--pul", 80, "--per", "mm", "--dt", "10ms", "--speeds", "5,10").stdout
    assert b.startswith("pul 80 per mm, k 1, dt 0.01 s: omega_lim 1.25 mm/s")
    doc = json.loads(_ok("bounds", "--pul", 80, "--per", "mm", "--dt", "10ms", "--speeds",
                         "5,10", "--format", "json").stdout)
    assert list(doc)[:3] == ["schema", "pul", "per"] and doc["per"] == "mm"
    i = _ok("info", CAPTURE, "--pul", 160, "--per", "um").stdout
    assert "um/s at pul 160 per um" in i


@pytest.mark.parametrize("args", [
    ("estimate", CAPTURE, "--pul", 160, "--dt", "1ms"),
    ("bounds", "--pul", 160, "--dt", "1ms"),
    ("info", CAPTURE),
    ("sweep", CAPTURE, "--pul", 160, "--dt", "1ms")], ids=lambda a: a[0])
def test_an_unknown_unit_is_one_error_line(args, tmp_path):
    r = encspeed_here(*args, "--per", "furlong", cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == "" and os.listdir(tmp_path) == []
    assert r.stderr.strip().splitlines() == [
        "error: --per 'furlong' is not a unit: use rev, deg, mm, um or in (what --pul pulses "
        "are counted per)"]
