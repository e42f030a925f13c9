"""The plate of the paper's experiment (Section 5, Fig. 7): a Rayleigh-Ritz digital twin.

Plate theory: **Kirchhoff-Love (classical thin-plate) theory**, h / b = 0.04, so shear
deformation and rotary inertia (Mindlin) change the modes used here by well under 1 %.
The transverse displacement is expanded in products of Legendre polynomials,
w(x, y) = sum_ij q_ij P_i(2x/a - 1) P_j(2y/b - 1) (no geometric constraint), and the
Rayleigh-Ritz stiffness and mass matrices come from the strain and kinetic energies

    U = D/2 int [w_xx^2 + w_yy^2 + 2 nu w_xx w_yy + 2 (1 - nu) w_xy^2] dA
        + 1/2 int_0^a [k_t w(x, 0)^2 + k_r w_y(x, 0)^2] dx,
    T = rho h / 2 int w_t^2 dA + M_B / 2 w_t(x_B, y_B)^2,     D = E h^3 / (12 (1 - nu^2)),

integrated by Gauss-Legendre quadrature (exact for the polynomial integrands; the
separable integrals are Kronecker products of 1-D ones). The edge y = 0 (the 190 mm edge,
x in [0, a]) is the clamp, a distributed translational spring k_t (N/m per m) and a
rotational spring k_r (N m/rad per m); both -> infinity is the ideal clamp, which gives
138.9 / 413.2 / 859.6 Hz for the bare plate (first bending, first torsion, second
bending; converged to 0.1 Hz with the default 10 x 12 basis). The generalized
eigenproblem K phi = w^2 M phi (``scipy.linalg.eigh``) gives mass-normalized modes; the
driving-point accelerance at the actuator point B is the modal sum

    G(s) = a / f = sum_r phi_r(B)^2 s^2 / (s^2 + 2 zeta w_r s + w_r^2),

realized with states (q_r, q_r') and D = sum_r phi_r(B)^2 (the mass line of the retained
modes). The accelerometer (point C of Fig. 7(a)) is on the back of the plate at the
actuator position, so the output is the acceleration at B.

The proof mass m0 of the actuator is *not* part of this model: it rides on its
suspension and is added by :func:`hinf_casadi.actual_system` (as for every structure).
M_B is the part of the actuator rigidly fixed to the plate (housing, coil former,
mounting screw) plus the accelerometer.

Calibration (:meth:`PlateStructure.paper`, :func:`hinf_casadi.paper.calibrate_plate`).
The paper gives the
plate's dimensions and material (aluminium) and measured peaks at 114 Hz (1st) and
257 Hz (its "3rd peak") with the actuator mounted, but neither the positions of A, B, C
(Fig. 7(a) is not dimensioned in the text), nor the actuator's fixed mass, nor the clamp.
The bare, ideally clamped plate computes to 139 / 413 / 860 Hz. A point mass and a
rotational clamp spring alone cannot bring the first two modes to 114 / 257 Hz: the
torsion / bending ratio stays >= 2.75 for any mass up to 0.3 kg anywhere on the plate
and any rotational stiffness (a softer rotational clamp lowers bending faster than
torsion), while the paper's ratio is 2.25. The torsion mode is sensitive to the
*translational* compliance of a real clamp (the root of a twisting cantilever moves
up on one side and down on the other), so the clamp is modelled with both stiffnesses.
The calibrated twin therefore has

* actuator point B = (150, 208) mm from the clamped corner (x along the clamp, y along
  the free length; 40 mm from the free side edge and from the free end, where both the
  first bending and the first torsion mode move, as a twin of a controller for "each
  mode up to 500 Hz" needs) -- assumed;
* M_B = 0.10 kg fixed at B -- assumed (the paper gives only the moving mass 0.2013 kg;
  0.10 kg is a typical housing + coil + accelerometer mass for an inertial actuator with
  that moving mass);
* k_t and k_r calibrated so that the uncontrolled FRF of :func:`~hinf_casadi.actual_system`
  (plate + the Table 1 actuator on its suspension) peaks at 114 Hz and 257 Hz: the
  first bending and the first torsion mode of the twin. The paper's "2nd peak" (its
  frequency is not given) has no counterpart in a clamped plate (the torsion mode is
  the plate's second) -- it is attributed to the rig (shaker, clamp) and not modelled;
* zeta = 0.005 for every mode -- assumed (damping cannot be calibrated from peak
  frequencies; 0.5 % is typical of a bolted-clamp aluminium plate, and the paper's
  figures are not reproduced in its text).

Plate material: aluminium, E = 70 GPa, nu = 0.33, rho = 2700 kg/m^3 (the alloy is not
stated).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.linalg as sl
from numpy.polynomial import legendre as leg

from .. import _validate as v
from ..exceptions import ParameterError
from ._base import Structure

__all__ = ["PlateStructure"]

# Calibrated clamp of the paper twin (see the module docstring; recomputed by
# calibrate_plate() and checked in tests/test_plate.py).
_PAPER_KT = 3.055e7
_PAPER_KR = 1.014e6


def _legendre_rows(n: int, t: np.ndarray, scale: float) -> np.ndarray:
    """P_i, dP_i/dx, d2P_i/dx2 (i < n) at t in [-1, 1]; x = t / scale. Shape (3, n, t.size)."""
    out = np.empty((3, n, t.size))
    for i in range(n):
        c = np.zeros(i + 1)
        c[i] = 1.0
        out[0, i] = leg.legval(t, c)
        out[1, i] = leg.legval(t, leg.legder(c)) * scale
        out[2, i] = leg.legval(t, leg.legder(c, 2)) * scale * scale
    return out


@dataclass(frozen=True)
class PlateStructure(Structure):
    """A cantilever plate with a fixed mass at the actuator point, as a modal model.

    See the module docstring for the theory (Kirchhoff plate, Rayleigh-Ritz) and the
    calibration of :meth:`paper`. A :class:`~hinf_casadi.structures.Structure`: accepted
    by every ``structure=`` parameter (its modal state space :attr:`system` is used).

    Parameters
    ----------
    width : float
        a, length of the clamped edge (m), x in [0, a].
    length : float
        b, free length from the clamp (m), y in [0, b].
    thickness : float
        h (m).
    youngs_modulus : float
        E (Pa).
    poisson : float
        nu, in [0, 0.5).
    density : float
        rho (kg/m^3).
    actuator_point : (float, float)
        (x_B, y_B) in m: where the actuator acts and the acceleration is measured.
    fixed_mass : float
        M_B (kg) rigidly fixed at B (the actuator's non-moving part and the sensor).
    clamp_translational_stiffness : float
        k_t (N/m per m of clamped edge), > 0.
    clamp_rotational_stiffness : float
        k_r (N m/rad per m of clamped edge), >= 0.
    damping_ratio : float
        Modal damping ratio zeta of every mode, >= 0.
    n_modes : int
        Modes kept in ``system`` (>= 1).
    basis : (int, int)
        Legendre polynomials along x and y (>= 4 each).
    """

    width: float = 0.190
    length: float = 0.248
    thickness: float = 0.010
    youngs_modulus: float = 70e9
    poisson: float = 0.33
    density: float = 2700.0
    actuator_point: tuple = (0.150, 0.208)
    fixed_mass: float = 0.10
    clamp_translational_stiffness: float = _PAPER_KT
    clamp_rotational_stiffness: float = _PAPER_KR
    damping_ratio: float = 0.005
    n_modes: int = 10
    basis: tuple = (10, 12)

    def __post_init__(self):
        for name, unit in (("width", "m"), ("length", "m"), ("thickness", "m"),
                           ("youngs_modulus", "Pa"), ("density", "kg/m^3"),
                           ("clamp_translational_stiffness", "N/m per m")):
            object.__setattr__(self, name, v.positive(f"plate {name}", getattr(self, name),
                                                      unit))
        object.__setattr__(self, "poisson", v.in_range("plate poisson", self.poisson, 0.0,
                                                       0.5, hi_open=True))
        for name, unit in (("fixed_mass", "kg"), ("clamp_rotational_stiffness",
                                                  "N m/rad per m"), ("damping_ratio", "")):
            object.__setattr__(self, name, v.nonnegative(f"plate {name}", getattr(self, name),
                                                         unit))
        try:
            x, y = self.actuator_point
        except (TypeError, ValueError):
            raise ParameterError(f"actuator_point = {self.actuator_point!r}; allowed: (x, y) "
                                 "in m") from None
        x = v.in_range("actuator_point x", x, 0.0, self.width)
        y = v.in_range("actuator_point y", y, 0.0, self.length)
        object.__setattr__(self, "actuator_point", (x, y))
        try:
            nx, ny = self.basis
        except (TypeError, ValueError):
            raise ParameterError(f"basis = {self.basis!r}; allowed: (nx, ny) ints >= 4") from None
        object.__setattr__(self, "basis", (v.integer("basis[0]", nx, 4, 30),
                                           v.integer("basis[1]", ny, 4, 30)))
        object.__setattr__(self, "n_modes", v.integer("n_modes", self.n_modes, 1,
                                                      self.basis[0] * self.basis[1]))

    @classmethod
    def paper(cls, n_modes: int = 10) -> PlateStructure:
        """The twin of Section 5: 190 x 248 x 10 mm aluminium, calibrated to 114 / 257 Hz.

        Calibrated values (module docstring): clamp k_t = 3.055e7 N/m per m, k_r = 1.014e6
        N m/rad per m; assumed: B = (150, 208) mm, M_B = 0.10 kg, zeta = 0.005.

        Parameters
        ----------
        n_modes : int
            Modes kept (default 10, up to about 6 kHz).

        Returns
        -------
        PlateStructure
        """
        return cls(n_modes=n_modes)

    def bare(self) -> PlateStructure:
        """The same plate ideally clamped and without the fixed mass (139 / 413 / 860 Hz)."""
        from dataclasses import replace

        return replace(self, fixed_mass=0.0, clamp_translational_stiffness=1e13,
                       clamp_rotational_stiffness=1e11)

    @property
    def flexural_rigidity(self) -> float:
        """D = E h^3 / (12 (1 - nu^2)) in N m."""
        return self.youngs_modulus * self.thickness**3 / (12.0 * (1.0 - self.poisson**2))

    @property
    def mass(self) -> float:
        """Plate mass rho a b h (kg), without the fixed mass."""
        return self.density * self.width * self.length * self.thickness

    def _modes(self):
        return _modes_cached(self)

    @property
    def natural_frequencies_hz(self) -> np.ndarray:
        """Undamped natural frequencies (Hz) of the plate with M_B, all Ritz modes."""
        return self._modes()[0] / (2 * math.pi)

    @property
    def participation(self) -> np.ndarray:
        """phi_r(B) of the mass-normalized modes (1/sqrt(kg)), all Ritz modes."""
        return self._modes()[1]

    def shape(self, mode: int, x, y) -> np.ndarray:
        """Mass-normalized shape of a mode at points (x, y) in m.

        Parameters
        ----------
        mode : int
            Mode index (0 = lowest).
        x, y : array_like
            Coordinates (m), broadcast together.

        Returns
        -------
        numpy.ndarray
        """
        mode = v.integer("mode", mode, 0, self.basis[0] * self.basis[1] - 1)
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        nx, ny = self.basis
        X = _legendre_rows(nx, 2 * x.ravel() / self.width - 1, 1.0)[0]
        Y = _legendre_rows(ny, 2 * y.ravel() / self.length - 1, 1.0)[0]
        q = self._modes()[2][:, mode].reshape(nx, ny)
        return np.einsum("ip,ij,jp->p", X, q, Y).reshape(x.shape)

    @functools.cached_property
    def system(self) -> ct.StateSpace:
        """Force (N) at B to acceleration (m/s^2) at B: the modal state space (module doc)."""
        w, phi, _ = self._modes()
        n = self.n_modes
        w, phi = w[:n], phi[:n]
        z = self.damping_ratio
        A = np.zeros((2 * n, 2 * n))
        B = np.zeros((2 * n, 1))
        C = np.zeros((1, 2 * n))
        for r in range(n):
            A[2 * r, 2 * r + 1] = 1.0
            A[2 * r + 1, 2 * r] = -w[r] ** 2
            A[2 * r + 1, 2 * r + 1] = -2 * z * w[r]
            B[2 * r + 1, 0] = phi[r]
            C[0, 2 * r] = -phi[r] * w[r] ** 2
            C[0, 2 * r + 1] = -2 * z * w[r] * phi[r]
        D = np.array([[float(np.sum(phi**2))]])
        states = [s for r in range(n) for s in (f"q{r}", f"qd{r}")]
        return ct.ss(A, B, C, D, inputs=["f"], outputs=["a_1"], states=states,
                     name="paper plate twin" if self._is_paper() else "plate twin")

    def state_space(self) -> ct.StateSpace:
        """The modal model :attr:`system` (force -> acceleration at B)."""
        return self.system

    @property
    def name(self) -> str:
        """``"paper plate twin"`` or ``"plate twin"``."""
        return "paper plate twin" if self._is_paper() else "plate twin"

    def describe(self) -> str:
        """``"plate twin (n modes)"``, ``"paper plate twin (...)"`` for :meth:`paper`."""
        return f"{self.name} ({self.n_modes} modes)"

    def _is_paper(self) -> bool:
        return self == PlateStructure(n_modes=self.n_modes)

    def summary(self) -> str:
        """One line: geometry, clamp, mass, damping and the first modes."""
        f = self.natural_frequencies_hz[:4]
        return (f"{self.width * 1e3:.0f} x {self.length * 1e3:.0f} x {self.thickness * 1e3:.0f} mm "
                f"plate, B = ({self.actuator_point[0] * 1e3:.0f}, "
                f"{self.actuator_point[1] * 1e3:.0f}) mm, M_B = {self.fixed_mass:.3g} kg, "
                f"clamp k_t = {self.clamp_translational_stiffness:.3g} N/m/m, k_r = "
                f"{self.clamp_rotational_stiffness:.3g} N m/rad/m, zeta = {self.damping_ratio:.3g}"
                f"; modes " + ", ".join(f"{x:.1f}" for x in f) + " Hz (without the proof mass)")


@functools.lru_cache(maxsize=64)
def _modes_cached(p: PlateStructure):
    """(w [rad/s], phi(B), eigenvectors) of the Ritz model, sorted by frequency."""
    nx, ny = p.basis
    a, b = p.width, p.length
    nq = max(nx, ny) + 8
    t, wq = leg.leggauss(nq)
    X = _legendre_rows(nx, t, 2.0 / a)
    Y = _legendre_rows(ny, t, 2.0 / b)
    wx, wy = wq * a / 2, wq * b / 2

    def gram(V, i, j, w):
        return (V[i] * w) @ V[j].T

    X00, X11, X22, X02 = gram(X, 0, 0, wx), gram(X, 1, 1, wx), gram(X, 2, 2, wx), \
        gram(X, 0, 2, wx)
    Y00, Y11, Y22, Y02 = gram(Y, 0, 0, wy), gram(Y, 1, 1, wy), gram(Y, 2, 2, wy), \
        gram(Y, 0, 2, wy)
    nu = p.poisson
    K = p.flexural_rigidity * (np.kron(X22, Y00) + np.kron(X00, Y22)
                               + nu * (np.kron(X02.T, Y02) + np.kron(X02, Y02.T))
                               + 2 * (1 - nu) * np.kron(X11, Y11))
    y0 = _legendre_rows(ny, np.array([-1.0]), 2.0 / b)[:, :, 0]
    K = K + np.kron(X00, p.clamp_translational_stiffness * np.outer(y0[0], y0[0])
                    + p.clamp_rotational_stiffness * np.outer(y0[1], y0[1]))
    M = p.density * p.thickness * np.kron(X00, Y00)
    xb, yb = p.actuator_point
    Nb = np.kron(_legendre_rows(nx, np.array([2 * xb / a - 1]), 1.0)[0][:, 0],
                 _legendre_rows(ny, np.array([2 * yb / b - 1]), 1.0)[0][:, 0])
    M = M + p.fixed_mass * np.outer(Nb, Nb)
    lam, V = sl.eigh(K, M)
    w = np.sqrt(np.maximum(lam, 0.0))
    phi = V.T @ Nb
    return w, phi, V
