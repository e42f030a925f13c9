"""The DSP chain a controller runs in: :class:`Sampled` and its analog :class:`Butterworth`.

A controller on a DSP at fs = 1/T sees the acceleration through an ADC and drives the
amplifier through a DAC (zero-order hold). The paper's experiment (Section 5.1) passes
the command through a 4th-order analog Butterworth low-pass "to prevent spillover";
the same filter is the usual anti-aliasing filter in front of an ADC. :class:`Sampled`
holds every option of that chain -- sample rate, computation delay, the filter and
where it sits, an optional sensor filter before the ADC, the discretization method
(Tustin with optional prewarping, ZOH, FOH) and what is done with controller poles at
or above fs/2 -- so that one object describes the chain for
:func:`hinf_casadi.synthesize` (``dsp=``), :func:`hinf_casadi.implement` and the
archive.

Frequency responses of the chain (all at absolute frequencies f in Hz, w = 2 pi f):

* ZOH (DAC), normalized to unit DC gain: H0(j w) = (1 - e^{-j w T}) / (j w T);
* computation delay of d samples: e^{-j w d T};
* analog filters F (after the DAC or before the ADC) and S (sensor, before the ADC);
* their product :meth:`Sampled.multiplier` = H0 e^{-j w d T} F S, the factor by which
  the fundamental harmonic of the implemented controller differs from K_d(e^{j w T});
* Tustin's frequency warping :meth:`Sampled.warp`: K_d(e^{j w T}) = K(j w_w) with
  w_w = (2/T) tan(w T/2) (prewarped: w_p cot(w_p T/2) tan(w T/2)), periodic in w with
  period 2 pi fs, so a continuous prototype K designed against the warped frequencies
  is exactly the DSP's controller after Tustin.

The Butterworth realization is a cascade of first- and second-order sections in scaled
coordinates (every entry of A, B, C is of the order of the cutoff in rad/s, unit DC
gain), not a companion form, so that it stays accurate next to the stiff virtual
structure (poles up to 42 kHz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from . import _validate as v
from .exceptions import ParameterError

__all__ = ["Butterworth", "Sampled", "MAX_ORDER", "METHODS", "FAST_MODE_POLICIES",
           "FILTER_POSITIONS", "zoh_response", "delay_response", "structure_damping_floor",
           "tustin_prototype"]

#: discretizations of the controller
METHODS = ("tustin", "zoh", "foh")
#: what is done with controller poles at or above fs/2
FAST_MODE_POLICIES = ("residualize", "truncate", "keep")
#: where the Butterworth sits: before the ADC (anti-aliasing) or after the DAC (the paper's)
FILTER_POSITIONS = ("input", "output")
#: highest filter order accepted
MAX_ORDER = 12


@dataclass(frozen=True)
class Butterworth:
    """Analog Butterworth low-pass filter of the DSP loop (paper Section 5.1: order 4).

    Give the cutoff either in Hz (``cutoff_hz``) or as a fraction of the sample
    rate (``cutoff_fraction``; 0.25 is fs/4, resolved by :class:`Sampled`).
    ``Butterworth()`` is the 4th-order filter at fs/4.

    Parameters
    ----------
    order : int
        Filter order, 1 to 12 (default 4, as in the paper).
    cutoff_hz : float, optional
        -3 dB cutoff frequency in Hz (> 0). At implementation time it must lie
        below fs/2.
    cutoff_fraction : float, optional
        Cutoff as a fraction of fs, in (0, 0.5). Used when ``cutoff_hz`` is not
        given (default 0.25 when neither is).

    Attributes
    ----------
    order : int
    cutoff_hz : float or None
    cutoff_fraction : float or None

    Examples
    --------
    >>> from hinf_casadi import Butterworth
    >>> Butterworth(order=4, cutoff_hz=2500.0).describe()
    '4th-order analog Butterworth low-pass, cutoff 2500 Hz'
    >>> Butterworth().resolve(10000.0).cutoff_hz
    2500.0
    """

    order: int = 4
    cutoff_hz: float | None = None
    cutoff_fraction: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "order", v.integer("antialias order", self.order, 1, MAX_ORDER))
        if self.cutoff_hz is not None and self.cutoff_fraction is not None:
            raise ParameterError(
                f"antialias cutoff_hz = {self.cutoff_hz!r} and cutoff_fraction = "
                f"{self.cutoff_fraction!r}; allowed: one of them (Hz, or a fraction of fs)")
        if self.cutoff_hz is not None:
            object.__setattr__(self, "cutoff_hz",
                               v.positive("antialias cutoff_hz", self.cutoff_hz, "Hz"))
        else:
            frac = 0.25 if self.cutoff_fraction is None else self.cutoff_fraction
            object.__setattr__(self, "cutoff_fraction", v.in_range(
                "antialias cutoff_fraction (of fs)", frac, 0.0, 0.5, lo_open=True, hi_open=True))

    def cutoff_for(self, fs: float) -> float:
        """The cutoff in Hz at sample rate ``fs`` (Hz), checked to lie in (0, fs/2).

        Parameters
        ----------
        fs : float
            Sample rate in Hz.

        Returns
        -------
        float

        Raises
        ------
        ParameterError
            The cutoff is at or above fs/2.
        """
        fs = v.positive("fs", fs, "Hz")
        fc = self.cutoff_hz if self.cutoff_hz is not None else self.cutoff_fraction * fs
        if fc >= fs / 2:
            raise ParameterError(
                f"antialias cutoff_hz = {fc!r} Hz; allowed range: (0, fs/2) = (0, {fs / 2!r}) Hz "
                f"at fs = {fs!r} Hz (a low-pass at or above the Nyquist frequency does not "
                "stop aliasing)")
        return float(fc)

    def resolve(self, fs: float) -> Butterworth:
        """The same filter with its cutoff in Hz for sample rate ``fs``.

        Parameters
        ----------
        fs : float
            Sample rate in Hz; the cutoff must lie below fs/2 (:meth:`cutoff_for`).

        Returns
        -------
        Butterworth
        """
        return Butterworth(self.order, cutoff_hz=self.cutoff_for(fs))

    def _cutoff(self) -> float:
        if self.cutoff_hz is None:
            raise ParameterError(
                f"antialias cutoff_fraction = {self.cutoff_fraction!r} needs a sample rate; "
                "call resolve(fs) first (allowed: a filter with cutoff_hz)")
        return self.cutoff_hz

    def poles(self) -> np.ndarray:
        """Analog poles in rad/s (left half-plane, on the circle of radius 2 pi cutoff).

        Returns
        -------
        numpy.ndarray of complex
        """
        wc = 2 * math.pi * self._cutoff()
        k = np.arange(self.order)
        return wc * np.exp(1j * math.pi * (2 * k + self.order + 1) / (2 * self.order))

    def state_space(self) -> ct.StateSpace:
        """Scaled cascade realization, input ``y_in``, output ``y_out``, unit DC gain.

        Returns
        -------
        control.StateSpace
            Continuous-time, ``order`` states.
        """
        A, B, C = self.matrices()
        return ct.ss(A, B, C, np.zeros((1, 1)), inputs=["y_in"], outputs=["y_out"],
                     states=[f"lpf{i}" for i in range(self.order)], name="butterworth")

    def matrices(self) -> tuple:
        """(A, B, C) of :meth:`state_space` as float arrays (D = 0).

        Returns
        -------
        tuple of numpy.ndarray
        """
        wc = 2 * math.pi * self._cutoff()
        n = self.order
        A = np.zeros((n, n))
        B = np.zeros((n, 1))
        C = np.zeros((1, n))
        i = 0
        prev = None  # output row of the previous section
        sections = []
        if n % 2:
            sections.append(("first", 0.0))
        for k in range(n // 2):
            theta = math.pi * (2 * k + 1) / (2 * n)
            sections.append(("second", math.sin(theta)))  # damping ratio of the pole pair
        for kind, zeta in sections:
            if kind == "first":
                idx = [i]
                A[i, i] = -wc
                gain_in = np.array([wc])
            else:
                idx = [i, i + 1]
                A[i, i + 1] = wc
                A[i + 1, i] = -wc
                A[i + 1, i + 1] = -2 * zeta * wc
                gain_in = np.array([0.0, wc])
            if prev is None:
                B[idx, 0] = gain_in
            else:
                A[np.ix_(idx, range(n))] += np.outer(gain_in, prev)
            row = np.zeros(n)
            row[idx[0]] = 1.0
            prev = row
            i += len(idx)
        C[0] = prev
        return A, B, C

    def frequency_response(self, f_hz) -> np.ndarray:
        """Complex response at frequencies ``f_hz`` (Hz).

        Parameters
        ----------
        f_hz : array_like
            Frequencies in Hz.

        Returns
        -------
        numpy.ndarray of complex
        """
        s = 2j * math.pi * np.atleast_1d(np.asarray(f_hz, dtype=float))
        out = np.ones(s.shape, dtype=complex)
        for p in self.poles():
            out *= -p / (s - p)
        return out

    def describe(self) -> str:
        """One line, e.g. ``4th-order analog Butterworth low-pass, cutoff 2500 Hz``.

        Returns
        -------
        str
        """
        suffix = {1: "st", 2: "nd", 3: "rd"}.get(self.order if self.order < 20 else 0, "th")
        where = (f"cutoff {self.cutoff_hz:.6g} Hz" if self.cutoff_hz is not None
                 else f"cutoff {self.cutoff_fraction:g} fs")
        return f"{self.order}{suffix}-order analog Butterworth low-pass, {where}"


def _freq(frequency_hz) -> np.ndarray:
    f = np.asarray(frequency_hz, dtype=float)
    if not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ParameterError(f"frequency_hz = {frequency_hz!r}; allowed: finite values >= 0 Hz")
    return f


def structure_damping_floor(frequency_hz, structure_damping_ns_per_m: float,
                            above_hz: float | None = None,
                            below_ns_per_m: float = 0.0) -> np.ndarray:
    """The driving-point damping a structure is assumed to bring, N s/m, at each frequency.

    ``structure_damping_ns_per_m`` at f >= ``above_hz`` and ``below_ns_per_m`` (default 0)
    below (``structure_damping_ns_per_m`` at every frequency when ``above_hz`` is None):
    the floor of a sampled-passivity certificate and of
    ``Passivity(structure_damping_ns_per_m=..., above_hz=...)``.

    Parameters
    ----------
    frequency_hz : array_like
    structure_damping_ns_per_m : float
    above_hz : float or None
    below_ns_per_m : float

    Returns
    -------
    numpy.ndarray
    """
    f = np.asarray(frequency_hz, dtype=float)
    d = float(structure_damping_ns_per_m)
    if above_hz is None:
        return np.full(f.shape, max(d, float(below_ns_per_m)))
    return np.where(f >= above_hz, d, float(below_ns_per_m))


def zoh_response(frequency_hz, fs: float) -> np.ndarray:
    """Zero-order hold of a DAC at ``fs``, unit DC gain: (1 - e^{-j w T}) / (j w T).

    Parameters
    ----------
    frequency_hz : array_like
        Frequencies in Hz (>= 0).
    fs : float
        Sample rate in Hz.

    Returns
    -------
    numpy.ndarray of complex
        1 at f = 0; zeros at multiples of fs.
    """
    f = _freq(frequency_hz)
    x = np.pi * f / fs                      # w T / 2
    return np.sinc(f / fs) * np.exp(-1j * x)   # sin(x)/x e^{-j x}


def delay_response(frequency_hz, fs: float, delay_samples: int) -> np.ndarray:
    """e^{-j w d T}: the computation delay of ``delay_samples`` samples at ``fs``.

    Parameters
    ----------
    frequency_hz : array_like
        Frequencies in Hz.
    fs : float
        Sample rate in Hz.
    delay_samples : int
        d >= 0.

    Returns
    -------
    numpy.ndarray of complex
    """
    f = _freq(frequency_hz)
    return np.exp(-2j * np.pi * f * delay_samples / fs)


@dataclass(frozen=True)
class Sampled:
    """The DSP chain: sample rate, delay, filters and discretization of the controller.

    Pass it as ``hc.synthesize(..., dsp=hc.Sampled(...))`` to design for the chain, or
    to :func:`hinf_casadi.implement`; a :class:`~hinf_casadi.Design` made for a chain
    stores it (``design.dsp``) and the archive round-trips it.

    Parameters
    ----------
    fs : float
        Sample rate in Hz (> 0).
    delay_samples : int
        Samples between the ADC sample and the DAC update that uses it (>= 0; default
        1: the output computed from sample k is written at k + 1).
    antialias : Butterworth or None
        The analog low-pass in the loop; default 4th order at fs/4. Its cutoff must
        lie below fs/2.
    filter_position : {"input", "output"}
        Where ``antialias`` sits: before the ADC (default) or after the DAC (the
        paper's Section 5.1). The fundamental response, the sampled loop's poles and
        the sampled-passivity certificate do not depend on it: the loop sees the
        filters only through their product with the structure at each harmonic.
    sensor : Butterworth or None
        An additional analog filter in front of the ADC (default none).
    method : {"tustin", "zoh", "foh"}
        Discretization of a continuous controller (default Tustin).
    prewarp_hz : float or None
        Tustin only: the frequency in (0, fs/2) Hz where K_d equals K exactly.
    fast_modes : {"residualize", "truncate", "keep"}
        What :func:`~hinf_casadi.implement` does with controller poles at or above
        fs/2 (default residualize); a design made for the chain uses ``"keep"``: its
        continuous prototype is the DSP's controller after Tustin, poles included.

    Raises
    ------
    ParameterError
        A value outside its range (named, with the range).

    Examples
    --------
    >>> import hinf_casadi as hc
    >>> chain = hc.Sampled(10e3, antialias=hc.Butterworth(order=4, cutoff_hz=2500.0))
    >>> chain.nyquist_hz
    5000.0
    >>> for part in chain.describe().split(", "):
    ...     print(part)
    fs = 10000 Hz
    delay 1 sample
    4th-order analog Butterworth low-pass
    cutoff 2500 Hz (before the ADC)
    tustin
    """

    fs: float
    delay_samples: int = 1
    antialias: Butterworth | None = Butterworth(order=4, cutoff_fraction=0.25)
    filter_position: str = "input"
    sensor: Butterworth | None = None
    method: str = "tustin"
    prewarp_hz: float | None = None
    fast_modes: str = "residualize"

    def __post_init__(self):
        fs = v.positive("fs", self.fs, "Hz")
        object.__setattr__(self, "fs", fs)
        object.__setattr__(self, "delay_samples",
                           v.integer("delay_samples", self.delay_samples, 0, 10000))
        for name in ("antialias", "sensor"):
            filt = getattr(self, name)
            if filt is not None:
                if not isinstance(filt, Butterworth):
                    raise ParameterError(f"{name} is a {type(filt).__name__}; allowed: a "
                                         "Butterworth or None")
                object.__setattr__(self, name, filt.resolve(fs))
        if self.filter_position not in FILTER_POSITIONS:
            raise ParameterError(f"filter_position = {self.filter_position!r}; allowed: "
                                 "'input' (before the ADC) or 'output' (after the DAC)")
        if self.method not in METHODS:
            raise ParameterError(f"method = {self.method!r}; allowed: "
                                 + ", ".join(repr(m) for m in METHODS))
        if self.prewarp_hz is not None:
            if self.method != "tustin":
                raise ParameterError(f"prewarp_hz = {self.prewarp_hz!r} Hz with method = "
                                     f"{self.method!r}; allowed: prewarp_hz only with "
                                     "method='tustin'")
            object.__setattr__(self, "prewarp_hz", v.in_range(
                "prewarp_hz (Hz)", self.prewarp_hz, 0.0, fs / 2, lo_open=True, hi_open=True))
        if self.fast_modes not in FAST_MODE_POLICIES:
            raise ParameterError(f"fast_modes = {self.fast_modes!r}; allowed: "
                                 + ", ".join(repr(p) for p in FAST_MODE_POLICIES))

    @property
    def dt(self) -> float:
        """Sample period T = 1/fs in s."""
        return 1.0 / self.fs

    @property
    def nyquist_hz(self) -> float:
        """fs/2 in Hz."""
        return self.fs / 2.0

    def filters(self) -> tuple:
        """The analog filters in the loop (``antialias`` and ``sensor``, those present)."""
        return tuple(f for f in (self.antialias, self.sensor) if f is not None)

    def relative_degree(self) -> int:
        """Total order of the analog low-pass filters in the loop (their relative degree)."""
        return sum(f.order for f in self.filters())

    def filter_response(self, frequency_hz) -> np.ndarray:
        """Product of the analog filters' responses at ``frequency_hz`` (Hz)."""
        f = _freq(frequency_hz)
        out = np.ones(f.shape, dtype=complex)
        for filt in self.filters():
            out = out * filt.frequency_response(f).reshape(f.shape)
        return out

    def multiplier(self, frequency_hz) -> np.ndarray:
        """ZOH x delay x filters at ``frequency_hz``: K_eff(j w) = K_d(e^{j w T}) x this.

        Parameters
        ----------
        frequency_hz : array_like
            Absolute frequencies in Hz (any, also above fs/2).

        Returns
        -------
        numpy.ndarray of complex
        """
        f = _freq(frequency_hz)
        return (zoh_response(f, self.fs) * delay_response(f, self.fs, self.delay_samples)
                * self.filter_response(f))

    def warp(self, frequency_hz) -> np.ndarray:
        """Tustin's prototype frequency (rad/s, signed) of each absolute frequency (Hz).

        K_d(e^{j w T}) = K(j warp(f)) for the Tustin transform of a continuous K (with
        this chain's prewarping). Periodic in f with period fs; negative on
        (fs/2, fs) mod fs, where K(-j x) = conj K(j x). At f = fs/2 mod fs it is
        infinite (the prototype's s -> infinity).

        Parameters
        ----------
        frequency_hz : array_like
            Absolute frequencies in Hz.

        Returns
        -------
        numpy.ndarray
        """
        if self.method != "tustin":
            raise ParameterError(f"method = {self.method!r}; allowed: 'tustin' (only Tustin "
                                 "maps a continuous prototype to K_d by a frequency warp)")
        f = _freq(frequency_hz)
        T = self.dt
        c = 2.0 / T
        if self.prewarp_hz is not None:
            wp = 2 * math.pi * self.prewarp_hz
            c = wp / math.tan(wp * T / 2)
        with np.errstate(divide="ignore", invalid="ignore"):
            return c * np.tan(np.pi * f * T)

    def for_design(self) -> Sampled:
        """The chain of a design made for it: Tustin, every controller pole kept."""
        from dataclasses import replace

        if self.method != "tustin":
            raise ParameterError(f"method = {self.method!r}; allowed: 'tustin' for a design "
                                 "made for the chain (the prototype is the DSP's controller "
                                 "after Tustin)")
        return replace(self, fast_modes="keep")

    def describe(self) -> str:
        """One line: rate, delay, filters, method."""
        parts = [f"fs = {self.fs:g} Hz", f"delay {self.delay_samples} sample"
                 + ("s" if self.delay_samples != 1 else "")]
        if self.antialias is not None:
            where = "before the ADC" if self.filter_position == "input" else "after the DAC"
            parts.append(f"{self.antialias.describe()} ({where})")
        if self.sensor is not None:
            parts.append(f"sensor {self.sensor.describe()}")
        m = self.method + (f" prewarped at {self.prewarp_hz:g} Hz" if self.prewarp_hz else "")
        parts.append(m)
        return ", ".join(parts)


def tustin_prototype(Kd: ct.StateSpace, dsp: Sampled) -> ct.StateSpace:
    """The continuous controller whose Tustin transform (with ``dsp``'s prewarping) is ``Kd``.

    The exact inverse of the bilinear map that :func:`hinf_casadi.implement` applies
    (scipy's ``cont2discrete(..., "bilinear")`` with the step h = T, or
    h = 2 tan(w_p T/2) / w_p prewarped at w_p): A = (2/h) (A_d - I)(A_d + I)^-1,
    B = (2/h) (A_d + I)^-1 B_d, C = 2 C_d (A_d + I)^-1, D = D_d - C B_d / 2. The
    prototype's response at warp(f) equals K_d(e^{j w T}) (:meth:`Sampled.warp`), so a
    discrete controller can be handed to a design made for the chain as its start.

    Parameters
    ----------
    Kd : control.StateSpace
        Discrete SISO controller with dt = 1/fs of ``dsp``, no pole at z = -1.
    dsp : Sampled
        The chain (Tustin).

    Returns
    -------
    control.StateSpace
        Continuous, as many states as ``Kd``, inputs ``a``, outputs ``u``.

    Raises
    ------
    ParameterError
        ``Kd`` not discrete at 1/fs, ``dsp`` not Tustin, or a pole of ``Kd`` at z = -1
        (the prototype's s -> infinity).
    """
    if not isinstance(dsp, Sampled) or dsp.method != "tustin":
        raise ParameterError(f"dsp = {dsp!r}; allowed: a Sampled chain with method='tustin'")
    if not isinstance(Kd, ct.StateSpace) or Kd.isctime() or \
            not math.isclose(float(Kd.dt), dsp.dt, rel_tol=1e-9):
        raise ParameterError(f"Kd.dt = {getattr(Kd, 'dt', None)!r}; allowed: a discrete "
                             f"StateSpace with dt = 1/fs = {dsp.dt!r} s")
    Ad, Bd, Cd, Dd = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (Kd.A, Kd.B, Kd.C, Kd.D))
    n = Ad.shape[0] if Kd.nstates else 0
    h = dsp.dt
    if dsp.prewarp_hz is not None:
        w0 = 2 * math.pi * dsp.prewarp_hz
        h = 2 * math.tan(w0 * dsp.dt / 2) / w0
    if n == 0:
        return ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), Dd,
                     inputs=["a"], outputs=["u"], name="prototype")
    M = Ad + np.eye(n)
    if np.linalg.cond(M) > 1e12:
        raise ParameterError("Kd has a pole at (or next to) z = -1; allowed: poles away from "
                             "z = -1 (the Tustin prototype would have a pole at infinity)")
    Minv = np.linalg.inv(M)
    A = (2.0 / h) * (Ad - np.eye(n)) @ Minv
    B = (2.0 / h) * Minv @ Bd
    C = 2.0 * Cd @ Minv
    D = Dd - 0.5 * C @ Bd
    return ct.ss(A, B, C, D, inputs=["a"], outputs=["u"], name="prototype")
