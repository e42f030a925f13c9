"""The analog low-pass of the DSP loop: :class:`~hinf_casadi.sampling.Butterworth` (re-export)."""

from ..sampling import MAX_ORDER, Butterworth

__all__ = ["Butterworth", "MAX_ORDER"]
