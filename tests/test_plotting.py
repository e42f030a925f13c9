"""Figures: Fig. 3, Fig. 6, controller Bode, robustness heat-map."""

from __future__ import annotations

import os
import subprocess
import sys

import control as ct
import numpy as np
import pytest
from _designs import paper_design
from matplotlib.figure import Figure

import hinf_casadi as hc
from hinf_casadi import paper
from hinf_casadi import plotting as P
from hinf_casadi.lft import frf
from hinf_casadi.paper import paper_frf


@pytest.fixture(scope="module")
def design():
    return paper_design()


def _line(ax, label):
    for ln in ax.get_lines():
        if ln.get_label() == label:
            return ln
    raise AssertionError(f"no line {label!r} in {[x.get_label() for x in ax.get_lines()]}")


def test_fig3_band_and_unit_gain(actuator, vs, tmp_path):
    fig = paper.plot_transmissibility(actuator, vs)
    assert isinstance(fig, Figure)
    ax_m, ax_p = fig.axes
    assert ax_m.get_xscale() == "log"
    assert "dB" in ax_m.get_ylabel() and "deg" in ax_p.get_ylabel()
    assert "Hz" in ax_p.get_xlabel()
    f_lo, f_hi = hc.valid_band(actuator, vs)
    spans = [p for p in ax_m.patches]
    assert len(spans) == 1
    x0, x1 = spans[0].get_x(), spans[0].get_x() + spans[0].get_width()
    assert (x0, x1) == pytest.approx((f_lo, f_hi), rel=1e-12)
    # eq (4): |T_xv x1| ~ 0 dB and phase ~ 0 deg well inside the band
    ln = _line(ax_m, r"$T_{x_v x_1}$")
    f, mag = ln.get_xdata(), ln.get_ydata()
    phase = ax_p.get_lines()[-1].get_ydata()
    inside = (f > 100.0) & (f < 1000.0)
    assert inside.sum() > 50
    assert np.max(np.abs(mag[inside])) < 0.05
    assert np.max(np.abs(phase[inside])) < 1.0
    # and the high-frequency roll-off well above the band: |T| << 1
    assert mag[-1] < -40.0
    files = P.save_figure(fig, tmp_path / "fig3")
    assert [os.path.basename(x) for x in files] == ["fig3.png", "fig3.pdf"]
    with open(files[0], "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    with open(files[1], "rb") as fh:
        assert fh.read(5) == b"%PDF-"


def test_fig6_curves_are_the_paper_frf(design, actuator, tmp_path):
    f = np.geomspace(50.0, 500.0, 400)
    fig = paper.plot_fig6({"Controller 2": design}, actuator, frequency_hz=f)
    axes = fig.axes
    assert len(axes) == 2
    ref = paper_frf(design.controller, actuator=actuator, frequency_hz=f)
    for i, ax in enumerate(axes):
        assert "Hz" in axes[-1].get_xlabel() and "dB" in ax.get_ylabel()
        cl = _line(ax, "Controller 2")
        ol = _line(ax, "Without control")
        np.testing.assert_allclose(cl.get_ydata(), 20 * np.log10(np.abs(ref.closed_loop[i])),
                                   rtol=0, atol=1e-12)
        np.testing.assert_allclose(ol.get_ydata(), 20 * np.log10(np.abs(ref.open_loop[i])),
                                   rtol=0, atol=1e-12)
        # the controller removes most of the 1st peak (paper Table 2: about -31 dB)
        assert ol.get_ydata().max() - cl.get_ydata().max() > 20.0
    assert "ErK: +50 %, ErC: -50 %" in axes[1].get_title()
    assert P.save_figure(fig, tmp_path / "fig6.png", formats="png") == [str(tmp_path /
                                                                           "fig6.png")]


def test_fig6_unstable_loop_is_not_drawn(design, actuator):
    """A destabilizing controller is listed as unstable and has no curve."""
    K_bad = ct.ss([], [], [], [[10.0]])  # u = 10 a_1: the passive actuator loop goes unstable
    frf = paper_frf(K_bad, actuator=actuator, frequency_hz=np.geomspace(50, 500, 50))
    assert not frf.closed_loop_stable.any()
    fig = paper.plot_fig6({"Controller 2": design, "bad": K_bad}, actuator,
                      frequency_hz=np.geomspace(50, 500, 50))
    for ax in fig.axes:
        bad = _line(ax, "bad: unstable")
        assert len(bad.get_xdata()) == 0
        assert len(_line(ax, "Controller 2").get_xdata()) == 50


def test_controller_bode(design):
    f = np.geomspace(1.0, 1e4, 300)
    fig = P.plot_controller_bode({"full": design, "static": ct.ss([], [], [], [[0.1]])},
                                 frequency_hz=f)
    ax_m, ax_p = fig.axes
    assert "dB" in ax_m.get_ylabel() and "N/(m/s" in ax_m.get_ylabel()
    assert "Hz" in ax_p.get_xlabel()
    h = frf(design.controller, 2 * np.pi * f)[:, 0, 0]
    np.testing.assert_allclose(_line(ax_m, "full").get_ydata(), 20 * np.log10(np.abs(h)),
                               atol=1e-12)
    np.testing.assert_allclose(_line(ax_m, "static").get_ydata(), 20 * np.log10(0.1),
                               atol=1e-12)
    single = P.plot_controller_bode(design.controller)
    assert len(single.axes[0].get_lines()) == 1


def test_robustness_heatmap(design):
    from hinf_casadi import robustness

    rep = robustness(design, grid=(5, 5))
    fig = P.plot_robustness(rep)
    assert isinstance(fig, Figure)
    labels = " ".join(ax.get_xlabel() + ax.get_ylabel() for ax in fig.axes)
    assert "%" in labels
    with pytest.raises(TypeError, match="RobustnessReport"):
        P.plot_robustness(object())
    # the report's own plot() is the same figure maker
    assert isinstance(rep.plot(quantity="max_real_part"), Figure)


def test_design_colors_are_stable_across_figures(design):
    """One colour per design in every figure: the Bode plot and Fig. 6 agree."""
    K = {"full order": design.controller, "gain": ct.ss([], [], [], [[1e-4]])}
    bode = P.plot_controller_bode(K)
    fig6 = paper.plot_fig6(K, frequency_hz=np.logspace(1, 3, 50))
    for name in K:
        cb = _line(bode.axes[0], name).get_color()
        c6 = _line(fig6.axes[0], name).get_color()
        assert cb == c6 == P.design_color(name)
    assert P.design_color("full order") != P.design_color("gain")


def test_order_colors_are_discrete():
    cmap, norm, ticks = P.order_colors([4, 1, 2, 4])
    assert ticks == [1, 2, 4] and cmap.N == 3
    colors = {tuple(cmap(norm(i))) for i in range(3)}
    assert len(colors) == 3
    with pytest.raises(hc.ParameterError, match="orders"):
        P.order_colors([])


def test_bad_inputs(design):
    with pytest.raises(ValueError, match="frequency_hz"):
        paper.plot_transmissibility(frequency_hz=[10.0, -1.0])
    with pytest.raises(TypeError, match="mapping"):
        paper.plot_fig6([design])
    with pytest.raises(TypeError, match="StateSpace, control.TransferFunction or Design"):
        paper.plot_fig6({"x": 1.0})
    with pytest.raises(ValueError, match="formats"):
        P.save_figure(Figure(), "x", formats=("svg",))


def test_headless_without_pyplot(tmp_path):
    """Figures are built and saved with no display and no backend configured."""
    code = (
        "from hinf_casadi import paper, plotting as P\n"
        f"P.save_figure(paper.plot_transmissibility(), {str(tmp_path / 'h')!r})\n"
        "import matplotlib\n"
        "assert not matplotlib.get_backend().lower().startswith(('qt', 'tk', 'gtk', 'wx'))\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "MPLBACKEND",
                                                            "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "h.png").stat().st_size > 1000
