"""The paper's figures, computed and drawn: Fig. 3 (eq 3) and Fig. 6 (Section 4).

The drawing is :mod:`hinf_casadi.plotting`; these functions compute what is drawn.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..lft import as_controller
from ..models import ProofMassActuator, VirtualStructure, transmissibility, valid_band
from ..plotting import plot_paper_frf, plot_transmissibility_curve
from ..plotting._style import freq_grid
from .fig6 import paper_frf

__all__ = ["plot_transmissibility", "plot_fig6"]


def plot_transmissibility(actuator: ProofMassActuator | None = None,
                          vs: VirtualStructure | None = None, frequency_hz=None):
    """Fig. 3: Bode plot of T_xv x1(s) = X_v/X_1 (eq 3) with the valid band shaded.

    The shaded band is where the design condition eq (9) holds
    (:func:`~hinf_casadi.valid_band`), inside which T_xv x1 ~ 1 (eq 4): gain 0 dB and
    phase 0 deg.

    Parameters
    ----------
    actuator : ProofMassActuator, optional
        Default :meth:`ProofMassActuator.paper` (Table 1).
    vs : VirtualStructure, optional
        Default :meth:`VirtualStructure.paper` (Table 1).
    frequency_hz : array_like, optional
        Frequencies in Hz; default 1 Hz - 1 MHz (2000 log-spaced points).

    Returns
    -------
    matplotlib.figure.Figure
    """
    actuator = ProofMassActuator.paper() if actuator is None else actuator
    vs = VirtualStructure.paper() if vs is None else vs
    f = freq_grid(frequency_hz, (1.0, 1e6, 2000))
    T = transmissibility(actuator, vs)
    num = np.asarray(T.num[0][0], dtype=float)
    den = np.asarray(T.den[0][0], dtype=float)
    s = 2j * np.pi * f
    return plot_transmissibility_curve(f, np.polyval(num, s) / np.polyval(den, s),
                                       valid_band(actuator, vs))


def plot_fig6(controllers: Mapping, actuator: ProofMassActuator | None = None, structure=None,
              errors=((0.0, 0.0), (0.5, -0.5)), frequency_hz=None):
    """Fig. 6: FRF without control and with each controller, per actuator error case.

    Disturbance force (N) to structure acceleration (m/s^2) on the actual system of
    Fig. 5 (no virtual structure; u = K a_1), see :func:`paper_frf`.

    Parameters
    ----------
    controllers : mapping of str to Design or control.StateSpace
        E.g. ``{"Controller 1": d1, "Controller 2": d2}``.
    actuator : ProofMassActuator, optional
        Nominal actuator; default Table 1.
    structure : optional
        Controlled object with a model; default Section 4.1.
    errors : sequence of (float, float)
        Actuator error cases (ErK, ErC) as fractions, one panel each.
    frequency_hz : array_like, optional
        Frequencies in Hz; default 10 Hz - 2 kHz (3000 log-spaced points).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not isinstance(controllers, Mapping) or not controllers:
        raise TypeError("controllers must be a non-empty mapping of name -> controller")
    actuator = ProofMassActuator.paper() if actuator is None else actuator
    f = freq_grid(frequency_hz, (10.0, 2000.0, 3000))
    frfs = {name: paper_frf(as_controller(K), actuator=actuator, structure=structure,
                            errors=errors, frequency_hz=f)
            for name, K in controllers.items()}
    return plot_paper_frf(frfs)
