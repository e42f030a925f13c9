"""Figures (matplotlib, headless-safe): one package draws every figure of hinf_casadi.

Every function returns a :class:`matplotlib.figure.Figure` created without pyplot, so
nothing depends on a GUI backend or on global figure state. Frequency axes are in Hz
(logarithmic), magnitudes in dB, every axis is labelled with its unit;
:func:`save_figure` writes PNG and PDF. Results draw themselves through this package
(``report.plot()``); the functions take the results (or plain arrays), never compute
designs, so the package sits below everything it draws.

* :func:`plot_controller_bode` -- Bode plot of one or more controllers K(s);
* :func:`plot_paper_frf` -- Fig. 6 from :func:`hinf_casadi.paper.paper_frf` results
  (:func:`hinf_casadi.paper.plot_fig6` computes and draws);
* :func:`plot_transmissibility_curve` -- Fig. 3 from T_xv x1 (``hc.paper.plot_transmissibility``);
* :func:`plot_robustness` -- the robustness heat-map over the actuator box;
* :func:`plot_frd_robustness` -- alpha(f) on measured data;
* :func:`plot_passivity` -- the added damping Re Z_a, nominal and worst case;
* :func:`plot_deficit` -- the sampled controller's deficit curve against a structure's
  own damping;
* :func:`plot_margin_vs_fs` -- alpha* of the sampled loop against the sample rate;
* :func:`plot_pareto` -- a sweep's scatter and Pareto front;
* :func:`plot_actuator_fit` -- an actuator identification;
* :func:`plot_full_vs_reduced` -- the full- vs reduced-order benchmark.

Colours: the uncontrolled response is always black; each design keeps one colour in
every figure of a session (:func:`design_color`); controller orders get a discrete
colour map (:func:`order_colors`). Legends sit outside the axes.
"""

from ._style import OPEN_LOOP_COLOR, design_color, order_colors, save_figure
from .benchmark import plot_full_vs_reduced
from .dsp import plot_deficit, plot_margin_vs_fs
from .frf import plot_controller_bode, plot_paper_frf, plot_transmissibility_curve
from .identify import plot_actuator_fit
from .robustness import plot_frd_robustness, plot_passivity, plot_robustness
from .sweeps import plot_pareto

__all__ = ["plot_controller_bode", "plot_paper_frf", "plot_transmissibility_curve",
           "plot_robustness", "plot_frd_robustness", "plot_passivity", "plot_deficit",
           "plot_margin_vs_fs",
           "plot_pareto", "plot_actuator_fit", "plot_full_vs_reduced", "save_figure",
           "design_color", "order_colors", "OPEN_LOOP_COLOR"]
