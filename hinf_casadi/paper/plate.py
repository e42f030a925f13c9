"""The paper's plate experiment (Section 5): calibration of the twin and the Table 3 analog.

The twin itself is :class:`hinf_casadi.structures.PlateStructure`; here its clamp is
calibrated to the paper's measured peaks (:func:`calibrate_plate`) and Table 3 is
re-run on it (:func:`table3_analog`).
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from .. import _validate as v
from ..analysis import peak_reduction
from ..exceptions import ParameterError
from ..models import CONTROL_BAND_HZ, ProofMassActuator, VirtualStructure, actual_system
from ..plant import generalized_plant
from ..robust import robustness
from ..sampling import Butterworth
from ..structures import PlateStructure
from ..synthesis import synthesize
from ..uncertainty import ActuatorUncertainty
from .reference import PAPER_PLATE_PEAKS_HZ, PAPER_TABLE3

__all__ = ["calibrate_plate", "table3_analog", "butterworth_lowpass", "TABLE3_CUTOFF_HZ"]

#: Assumed cutoff (Hz) of the 4th-order Butterworth of Section 5.1 in the Table 3 analog (the
#: paper gives neither the cutoff nor the DSP rate; see :func:`table3_analog`).
TABLE3_CUTOFF_HZ = 3000.0


def _uncontrolled_peaks(plate: PlateStructure, actuator, n: int = 2) -> np.ndarray:
    """Damped frequencies (Hz) of the n lowest plate modes with the actuator mounted."""
    A = np.asarray(actual_system(plate, actuator).A, dtype=float)
    lam = np.linalg.eigvals(A)
    fd = np.sort(np.abs(lam.imag[lam.imag > 0])) / (2 * math.pi)
    # the actuator's own suspension mode (~21 Hz) is not a plate peak
    f_act = math.sqrt(actuator.stiffness / actuator.mass) / (2 * math.pi)
    fd = fd[fd > 2.5 * f_act]
    return fd[:n]


def calibrate_plate(targets_hz=PAPER_PLATE_PEAKS_HZ, actuator=None, *,
                    base: PlateStructure | None = None) -> tuple[PlateStructure, dict]:
    """Clamp stiffnesses (k_t, k_r) that put the twin's first two peaks at ``targets_hz``.

    The peaks are those of the uncontrolled :func:`~hinf_casadi.actual_system` (the
    plate with the actuator mounted, proof mass on its suspension); their frequencies are
    the damped modal frequencies (the FRF peaks differ by O(zeta^2)). Solved by
    ``scipy.optimize.least_squares`` in log k_t, log k_r.

    Parameters
    ----------
    targets_hz : (float, float)
        Target first-bending and first-torsion peaks (Hz); default the paper's 114 / 257.
    actuator : ProofMassActuator, optional
        Actuator mounted for the calibration (default Table 1).
    base : PlateStructure, optional
        Geometry, material, point, fixed mass and damping (default :meth:`PlateStructure.paper`).

    Returns
    -------
    (PlateStructure, dict)
        The calibrated plate and ``{"k_t", "k_r", "peaks_hz", "residual"}``.

    Raises
    ------
    ParameterError
        Targets that the clamp cannot reach (residual above 0.1 %).
    """
    from dataclasses import replace

    from scipy import optimize

    actuator = ProofMassActuator.paper() if actuator is None else actuator
    base = PlateStructure.paper() if base is None else base
    t1, t2 = (v.positive("targets_hz[i]", x, "Hz") for x in targets_hz)

    def plate(x):
        return replace(base, clamp_translational_stiffness=float(math.exp(x[0])),
                       clamp_rotational_stiffness=float(math.exp(x[1])))

    def res(x):
        f = _uncontrolled_peaks(plate(x), actuator)
        return np.log(f / np.array([t1, t2]))

    x0 = np.log([base.clamp_translational_stiffness, max(base.clamp_rotational_stiffness, 1.0)])
    r = optimize.least_squares(res, x0, x_scale=1.0, xtol=1e-12, ftol=1e-12, max_nfev=60)
    p = plate(r.x)
    peaks = _uncontrolled_peaks(p, actuator)
    resid = float(np.max(np.abs(peaks / np.array([t1, t2]) - 1.0)))
    if resid > 1e-3:
        raise ParameterError(
            f"targets_hz = ({t1!r}, {t2!r}); the clamp reaches only {peaks[0]:.4g} / "
            f"{peaks[1]:.4g} Hz with this plate, point and fixed mass (residual {resid:.2%})")
    return p, {"k_t": p.clamp_translational_stiffness, "k_r": p.clamp_rotational_stiffness,
               "peaks_hz": tuple(float(x) for x in peaks), "residual": resid}


def butterworth_lowpass(cutoff_hz: float, order: int = 4) -> ct.StateSpace:
    """Analog Butterworth low-pass (unit DC gain) as a cascade of well-scaled sections.

    The realization of :class:`hinf_casadi.Butterworth` (scaled first- and second-order
    sections, so no entry exceeds a few w_c; a companion form of the 4th-order
    polynomial would span w_c^4 ~ 1e17), with the signal names of Section 5.1.

    Parameters
    ----------
    cutoff_hz : float
        -3 dB frequency (Hz).
    order : int
        Filter order (1..12; 4 in Section 5.1).

    Returns
    -------
    control.StateSpace
        SISO, continuous time.
    """
    F = Butterworth(order=order, cutoff_hz=cutoff_hz).state_space()
    return ct.ss(F.A, F.B, F.C, F.D, inputs="u_cmd", outputs="u",
                 name=f"butter{F.nstates}_{cutoff_hz:g}Hz")


def table3_analog(cutoff_hz: float | None = TABLE3_CUTOFF_HZ, plate: PlateStructure | None = None,
                  *, grid: int = 11, cases=PAPER_TABLE3) -> tuple:
    """The paper's Table 3 on the twin: five (ErK, ErC) cases, realized as Section 5.1 does.

    For each case the controller is designed (Controller 2: full-order Riccati, eqs
    15-18, Q = 0.32, R = 1.4e4, +-50 % box) for an actuator *model* altered by the error,
    k_model = k_0 / (1 + ErK), c_model = c_0 / (1 + ErC), so that the real, nominal
    Table 1 actuator has the errors (ErK, ErC) with respect to the model (it sits on a
    corner of the design box); the loop u = F(s) K(s) a_1 closes around the real
    actuator on the plate, with the 4th-order Butterworth F of Section 5.1 after the
    controller, modelled in continuous time (no sampling or DSP delay).

    Parameters
    ----------
    cutoff_hz : float or None
        Butterworth cutoff (Hz); default :data:`TABLE3_CUTOFF_HZ` (an assumption);
        ``None`` omits the filter.
    plate : PlateStructure, optional
        Default :meth:`PlateStructure.paper`.
    grid : int
        Grid of the robustness check (per axis).
    cases : sequence of dict
        Rows with ``erk``, ``erc`` (fractions); default the paper's five.

    Returns
    -------
    tuple of dict
        Per case: ``erk``, ``erc``, the paper's values (``paper_peak1_db``,
        ``paper_peak3_db``, when known), ``peak1_hz``, ``peak1_db``, ``peak3_hz``,
        ``peak3_db`` (the twin's peaks nearest 114 / 257 Hz), ``peak_to_peak_db``,
        ``stable``, ``design_actuator``, ``alpha`` (robustness checker on the plate over
        the design box), ``critical_frequency_hz``, ``beta`` (passivity margin),
        ``controller`` (the loop's F K).
    """

    plate = PlateStructure.paper() if plate is None else plate
    real = ProofMassActuator.paper()
    vs = VirtualStructure.paper()
    F = None if cutoff_hz is None else butterworth_lowpass(cutoff_hz, 4)
    rows = []

    for case in cases:
        erk, erc = float(case["erk"]), float(case["erc"])
        model = ProofMassActuator(real.mass, real.stiffness / (1 + erk),
                                  real.damping / (1 + erc))
        unc = ActuatorUncertainty.fraction(model, 0.5, 0.5)
        design = synthesize(generalized_plant(model, vs, unc))
        K = design.controller if F is None else ct.series(design.controller, F)
        red = peak_reduction(K, structure=plate, actuator=real, band=CONTROL_BAND_HZ)
        p1, p3 = (min(red.resonances, key=lambda res, t=t: abs(res.frequency_hz - t))
                  for t in PAPER_PLATE_PEAKS_HZ)
        rob = robustness(K, actuator=model, uncertainty=unc, structure=plate, grid=grid,
                         refine=False)
        rows.append({
            "erk": erk, "erc": erc,
            "paper_peak1_db": case.get("peak1_db"), "paper_peak3_db": case.get("peak3_db"),
            "peak1_hz": p1.frequency_hz, "peak1_db": p1.reduction_db,
            "peak3_hz": p3.frequency_hz, "peak3_db": p3.reduction_db,
            "peak_to_peak_db": red.peak_to_peak_db, "stable": red.stable,
            "design_actuator": model, "alpha": rob.margin,
            "critical_frequency_hz": rob.critical_frequency_hz,
            "beta": rob.passivity.margin if rob.passivity is not None else math.nan,
            "controller": K,
        })
    return tuple(rows)
