"""report/speed_figure.py: the estimate figure for steady and moving captures, envelopes."""

import os

import numpy as np
import pytest

from cli_run import ROOT, SAMPLE
from encspeed_cli.analysis.pipeline import estimate_capture
from encspeed_cli.report import speed_figure
from encspeed_cli.analysis.settings import Settings

SIGROK = os.path.join(ROOT, "tests", "data", "sigrok")


@pytest.fixture
def drawn(monkeypatch, tmp_path):
    """Draw a result's figure, keep the matplotlib Figure, and write the PNG for real."""
    kept = {}
    real = speed_figure.save

    def save(fig, path):
        kept["axes"] = [(ax.get_title(), ax.get_ylabel(), ax.get_ylim(), len(ax.lines),
                         len(ax.collections), [t.get_text() for t in
                                               (ax.get_legend().get_texts()
                                                if ax.get_legend() else [])],
                         len(ax.patches))
                        for ax in fig.axes]
        real(fig, path)

    monkeypatch.setattr(speed_figure, "save", save)

    def draw(result, units="rev/s"):
        path = str(tmp_path / "figure.png")
        speed_figure.estimate_figure(result, path, units)
        assert os.path.getsize(path) > 20_000  # a real PNG of two panels
        return kept["axes"]
    return draw


def test_envelope_keeps_every_extreme():
    rng = np.random.default_rng(1)
    t = np.sort(rng.random(1_000_000)) * 10
    v = rng.normal(size=t.size)
    centre, lo, hi = speed_figure.envelope(t, v, 900)
    assert centre.size == 900 and np.all(np.diff(centre) > 0)
    assert lo.min() == v.min() and hi.max() == v.max()
    column = (t >= 0) & (t < 10 / 900)  # the first column's own min and max
    assert lo[0] == v[column].min() and hi[0] == v[column].max()


def test_a_steady_capture_keeps_the_zoomed_view(drawn):
    result = estimate_capture(os.path.join(SAMPLE, "capture_24V.mat"),
                              Settings(pul=160, dt=1e-3, k=40, methods="sync-harmonic,mt"))
    (top, zoom) = drawn(result)
    ref = result.reference.speed_rev_s
    assert top[2][0] < ref < top[2][1] and top[2][1] - top[2][0] < 0.5 * ref  # zoomed
    assert "first 40 ms" in zoom[0]


def test_a_moving_capture_full_scale_with_an_error_panel(drawn):
    """The Smoothieware Y line with its plateaus: full scale from rest to 400 mm/s, the
    reference's curve, the plateaus shaded, the 32 000 period estimates as a band, and an
    error panel in % scaled to its 99th percentile."""
    path = os.path.join(SIGROK, "smoothieware", "smoothieware.sr")
    result = estimate_capture(path, Settings(pul=80, dt=0.01, channel="3",
                                             methods="period,mt", segments="auto"))
    (top, err) = drawn(result)
    assert top[2][0] <= 0 and top[2][1] > 399  # full scale
    assert "not steady" in top[0] and "plateaus" in top[0] and "bands" in top[0]
    assert any(t.startswith("reference (track)") for t in top[5])
    assert top[4] == 1  # the period band
    assert top[6] == 2 + len(result.segments) and len(result.segments) == 2  # spans shaded
    assert err[1] == "error (%)" and err[2][0] == -err[2][1] and err[2][1] < 50
    assert "off scale" in err[0]


def test_the_mouse_is_drawn_signed(drawn):
    path = os.path.join(SIGROK, "avago_adns_2051", "avago_adns_2051_move_mouse_left_right.sr")
    result = estimate_capture(path, Settings(pul=100, dt=0.01, quadrature="x4",
                                             methods="sync-harmonic,mt"))
    (top, err) = drawn(result)
    assert top[2][0] < -1.5 and top[2][1] > 1.5  # both directions, nothing clipped
    assert result.reference.series.w.min() < -1


def test_a_constant_reference_on_a_moving_capture_is_drawn_at_full_scale(drawn):
    """tachorpm against --reference mt: the estimates' own full scale, the constant line,
    and an error panel that says its errors are mostly the change of speed."""
    path = os.path.join(ROOT, "tests", "data", "tachorpm", "test_input.csv")
    result = estimate_capture(path, Settings(pul=1, dt=0.01, methods="period,mt",
                                             reference="mt"))
    (top, err) = drawn(result, "rpm")
    assert top[2][0] <= 0 and top[2][1] > 2900  # 600 .. 3000 rpm, not around 1800
    assert "one constant speed" in top[0] and "change of speed" in err[0]
