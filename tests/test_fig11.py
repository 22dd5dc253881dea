"""The paper's Fig. 11 from a sweep's rows: drawn for real (PNG, SVG, PDF) and checked."""

import re

import pytest

from encspeed_cli.batch import sweep as sw
from encspeed_cli.errors import InputError
from encspeed_cli.report.fig11 import sweep_figure
from cli_run import SAMPLE, encspeed, encspeed_here

CAPTURES = [f"{SAMPLE}/capture_{v}V.mat" for v in (3, 8, 16, 24)]


@pytest.fixture(scope="module")
def swept():
    plan = sw.plan(160, [1e-3, 1e-2], [1, 40], "fixed-time,sync-harmonic,mt,period")
    result = sw.sweep(sw.collect(CAPTURES), plan)
    assert not result.failed
    return result


@pytest.mark.parametrize("layout", ["dt", "methods"])
def test_series_markers_shared_axis_and_markers_over_lines(swept, tmp_path, layout):
    drawn = sweep_figure(swept.rows, str(tmp_path / "f.png"), swept.records,
                         plot_layout=layout)
    style = drawn["series"]
    assert len({m for m, _, _ in style.values()}) == len(style)  # a shape per series
    assert len({c for _, c, _ in style.values()}) == len(style)  # and a colour
    axes = drawn["axes"]
    assert len(axes) == (2 * 2 if layout == "dt" else 4 * 2)
    assert len({ax.get_ylim() for ax in axes}) == 1 and axes[0].get_yscale() == "log"
    for ax in axes:
        lines = [x for x in ax.get_lines() if x.get_linestyle() not in ("None", "")]
        markers = [x for x in ax.get_lines() if x.get_linestyle() in ("None", "")
                   and len(x.get_xdata())]
        assert lines and markers
        assert min(m.get_zorder() for m in markers) > max(x.get_zorder() for x in lines)
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"


def test_the_chosen_dt_and_k_and_zero_errors_at_the_floor(swept, tmp_path):
    rows = [dict(r) for r in swept.rows]
    for r in rows:
        if r["method"] == "mt" and r["capture"].endswith("capture_8V.mat"):
            r["max_abs_rel_error"] = 0.0
    drawn = sweep_figure(rows, str(tmp_path / "z.png"), swept.records, plot_dts=[1e-3],
                         plot_ks=[1])
    (ax,) = drawn["axes"]
    assert ax.get_title().startswith("dt 1 ms, k 1")
    zero = [x for x in ax.get_lines() if x.get_gid() == "zero"]
    assert len(zero) == 1 and list(zero[0].get_ydata()) == [ax.get_ylim()[0]]
    with pytest.raises(InputError, match="--plot-dt 5ms: not a dt of this sweep"):
        sweep_figure(rows, str(tmp_path / "x.png"), plot_dts=[5e-3])
    with pytest.raises(InputError, match="--plot-k 7: not a k"):
        sweep_figure(rows, str(tmp_path / "x.png"), plot_ks=[7])


def test_a_point_that_is_mostly_the_references_own_error_is_ringed(swept, tmp_path):
    records = {c: {**r, "reference_rel_error": {"": 1.0}} for c, r in swept.records.items()}
    drawn = sweep_figure(swept.rows, str(tmp_path / "r.png"), records, plot_dts=[1e-3],
                         plot_ks=[1])
    rings = [x for x in drawn["axes"][0].get_lines()
             if x.get_marker() == "o" and x.get_markersize() == 11]
    assert rings and len(rings[0].get_xdata()) > 0
    plain = sweep_figure(swept.rows, str(tmp_path / "p.png"), swept.records, plot_dts=[1e-3],
                         plot_ks=[1])
    assert not [x for x in plain["axes"][0].get_lines() if x.get_markersize() == 11]


def test_svg_and_pdf_hold_no_raster_image(tmp_path):
    for ext in (".svg", ".pdf"):
        out = tmp_path / f"fig{ext}"
        r = encspeed("sweep", *CAPTURES[:2], "--pul", 160, "--dt", "1ms", "-k", "1,40",
                     "--method", "sync-harmonic,mt", "--plot", out, "--plot-dt", "1ms")
        assert r.returncode == 0, r.stderr
        data = out.read_bytes()
        if ext == ".svg":
            assert b"<svg" in data and b"<image" not in data
        else:
            assert data[:5] == b"%PDF-" and not re.search(rb"/Subtype\s*/Image", data)


def test_a_plot_dt_the_sweep_lacks_is_refused_before_it_runs(tmp_path):
    r = encspeed_here("sweep", CAPTURES[0], "--pul", 160, "--dt", "1ms", "--plot",
                      tmp_path / "f.png", "--plot-dt", "2ms", "-o", tmp_path / "rows.csv")
    assert r.returncode == 2 and r.stderr.strip().splitlines()[-1] == \
        "error: --plot-dt 2ms: not a dt of this sweep (1 ms)"
    assert not (tmp_path / "rows.csv").exists()
