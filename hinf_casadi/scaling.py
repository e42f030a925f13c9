"""One documented scaling step for stiff generalized plants, and its exact inverse.

The paper's plant has poles from 21 Hz to 42 kHz and a control-to-output
feed-through of 1e5; unscaled, Riccati and LMI solvers lose many digits.
:func:`scale_plant` returns an *equivalent* plant G~ with

* time scaling  s = w0 s~  (w0 in rad/s; default: geometric mean of the
  smallest and largest pole magnitude, so G~'s poles sit around |s~| = 1),
* control and measurement scaling  u = S_u u~,  y = S_y y~  (defaults make
  the rows of D21 and columns of D12 unit-norm),
* diagonal state balancing  x = T x~  (powers of two, exact in floating
  point) of the stacked matrix [[A, B], [C, 0]].

Exogenous inputs and performance outputs are *not* scaled, so for every
controller K the closed loop F_l(G, K)(j w0 w~) equals F_l(G~, K~)(j w~) with
K = S_u K~(s / w0) S_y^-1 (:meth:`PlantScaling.controller_to_original`). In
particular H-infinity norms are identical.
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from . import _validate as v
from .exceptions import ParameterError
from .lft import balance_states as _balance_states
from .plant import GeneralizedPlant

__all__ = ["PlantScaling", "scale_plant"]


@dataclass(frozen=True, eq=False)
class PlantScaling:
    """The scaling that maps a plant G to its scaled copy G~.

    Attributes
    ----------
    time_scale : float
        w0 in rad/s; s = w0 s~ (one unit of scaled time is 1/w0 seconds).
    u_scale : numpy.ndarray
        S_u diagonal, shape (ncon,): u = S_u u~.
    y_scale : numpy.ndarray
        S_y diagonal, shape (nmeas,): y = S_y y~.
    state_scale : numpy.ndarray
        T diagonal, shape (n,): x = T x~.
    """

    time_scale: float
    u_scale: np.ndarray
    y_scale: np.ndarray
    state_scale: np.ndarray

    def controller_to_original(self, controller: ct.StateSpace) -> ct.StateSpace:
        """Map K~ designed on the scaled plant to K for the original plant."""
        return self._map(controller, self.time_scale, self.u_scale, 1.0 / self.y_scale)

    def controller_to_scaled(self, controller: ct.StateSpace) -> ct.StateSpace:
        """Map K for the original plant to K~ for the scaled plant."""
        return self._map(controller, 1.0 / self.time_scale, 1.0 / self.u_scale, self.y_scale)

    @staticmethod
    def _map(K, w, su, sy_inv):
        A, B, C, D = (np.asarray(M, dtype=float) for M in (K.A, K.B, K.C, K.D))
        nk = A.shape[0]
        A2 = w * A
        B2 = (w * B) * sy_inv[None, :] if nk else B.reshape(0, sy_inv.size)
        C2 = su[:, None] * C if nk else C.reshape(su.size, 0)
        D2 = su[:, None] * D * sy_inv[None, :]
        return ct.ss(A2, B2, C2, D2, inputs=list(K.input_labels), outputs=list(K.output_labels),
                     name=K.name)


def scale_plant(
    plant: GeneralizedPlant,
    time_scale: float | None = None,
    u_scale=None,
    y_scale=None,
    balance: bool = True,
) -> tuple[GeneralizedPlant, PlantScaling]:
    """Return a well-conditioned equivalent plant and the scaling that maps back.

    Parameters
    ----------
    plant : GeneralizedPlant
    time_scale : float, optional
        w0 in rad/s (> 0). Default: sqrt(min|p| max|p|) over the nonzero poles.
    u_scale, y_scale : float or array_like, optional
        S_u, S_y (> 0). Defaults: 1/||D12[:, j]|| and ||D21[i, :]|| (or 1
        when that block is zero).
    balance : bool
        Apply diagonal state balancing.

    Returns
    -------
    scaled : GeneralizedPlant
        Same signal names, partition and provenance; ``meta['scaling']`` holds
        the scaling.
    scaling : PlantScaling
    """
    if not isinstance(plant, GeneralizedPlant):
        raise TypeError(f"plant must be a GeneralizedPlant, got {type(plant).__name__}")
    A, B1, B2, C1, C2, D11, D12, D21, D22 = plant.blocks()
    if time_scale is None:
        mags = np.abs(np.linalg.eigvals(A)) if A.size else np.array([])
        mags = mags[mags > 1e-12 * max(1.0, mags.max(initial=0.0))]
        time_scale = float(np.sqrt(mags.min() * mags.max())) if mags.size else 1.0
    w0 = v.positive("time_scale", time_scale, "rad/s")

    def _vec(name, val, default, size):
        if val is None:
            return default
        arr = np.broadcast_to(np.asarray(val, dtype=float), (size,)).copy()
        if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise ParameterError(f"{name} = {val!r}; allowed range: finite and > 0")
        return arr

    n12 = np.linalg.norm(D12, axis=0)
    n21 = np.linalg.norm(D21, axis=1)
    su = _vec("u_scale", u_scale, np.where(n12 > 0, 1.0 / np.where(n12 > 0, n12, 1), 1.0),
              plant.ncon)
    sy = _vec("y_scale", y_scale, np.where(n21 > 0, n21, 1.0), plant.nmeas)
    sin = np.concatenate([np.ones(plant.nexo), su])
    sout = np.concatenate([np.ones(plant.nperf), 1.0 / sy])
    sys = plant.system
    As = A / w0
    Bs = (np.asarray(sys.B, dtype=float) * sin[None, :]) / w0
    Cs = np.asarray(sys.C, dtype=float) * sout[:, None]
    Ds = np.asarray(sys.D, dtype=float) * sout[:, None] * sin[None, :]
    t = np.ones(A.shape[0])
    if balance and A.size:
        As, Bs, Cs, t = _balance_states(As, Bs, Cs)
    scaling = PlantScaling(w0, su, sy, t)
    ssys = ct.ss(As, Bs, Cs, Ds, inputs=list(sys.input_labels), outputs=list(sys.output_labels),
                 states=list(sys.state_labels), name=f"{sys.name}_scaled")
    meta = dict(plant.meta)
    meta["scaling"] = scaling
    scaled = GeneralizedPlant(ssys, plant.nmeas, plant.ncon, plant.actuator, plant.vs,
                              plant.uncertainty, plant.Q, plant.R, plant.name, meta)
    return scaled, scaling
