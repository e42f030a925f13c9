"""From design to DSP: discretization, sampled-data certificate, coefficient export.

``implement(design, fs)`` turns a continuous-time controller into what a DSP
runs, and certifies the loop the DSP is part of::

    analog part                               DSP at fs = 1/T
    plant (actuator + virtual structure,      ADC (samples at t_k^-) -> delay z^-d
    or a structure) -- Butterworth F(s) ---->   -> K_d(z) (Tustin, SOS cascade)
        ^                                            |
        +------------------------- ZOH (DAC) <-------+

Modules: :mod:`hinf_casadi.sampling` (the chain: :class:`Sampled`, the Butterworth),
:mod:`.discretize` (fast modes,
discretization, sections, quantization), :mod:`.loop` (the sampled loop and
its exact ZOH discretization), :mod:`.certificate` (alpha* by rays, the
continuous-time estimate), :mod:`.simulate` (the time-simulation
cross-check), :mod:`.export` (C header, JSON), :mod:`.implementation`
(:func:`implement`, :class:`Implementation`, :func:`sweep_fs`).

Modelling decisions
-------------------
* **The filter's position.** The paper's 4th-order Butterworth sits on the
  control output, between the DSP and the amplifier (Section 5.1); an anti-aliasing
  filter sits in front of the sampler. For a SISO loop the two are the same for
  stability: the sampled loop sees the ZOH-equivalent of F(s) P(s) = P(s) F(s),
  so alpha* and the fundamental in-band response do not depend on where F
  sits. ``filter_position`` records it and the time simulation models it where
  it is. A filter before the ADC also makes the analog part strictly proper
  (the accelerometer otherwise sees the force directly).
* **Sampling instant and delay.** The ADC samples at t_k just before the DAC
  update; ``delay_samples = d`` applies the output computed from y_k from t_{k+d}
  on (d = 1: one sample of computation). The continuous-time estimate uses
  tau = (d + 1/2) T.
* **Controller poles above fs/2** (the full-order controller's 42 kHz mode):
  residualized by default, i.e. the fast modal part is replaced by its DC gain
  (exact at 0 Hz, in-band error O(f / 42 kHz)); ``truncate`` and ``keep`` are the
  alternatives. Always reported with a HinfCasadiWarning and the effect on the
  continuous alpha* and reduction.
* **Discrete stability** means |z| < 1 - 1e-12 (:data:`.loop.DISCRETE_TOL`).
* **alpha* of the sampled loop** is the first crossing of the spectral radius
  along 64 rays of the box (see :mod:`.certificate`), not a proof; it is
  checked against an 11 x 11 grid of the box, against time simulation at
  {-1, 0, 1}^2, and, in the benchmark, against a dense reference.
* **Reduction on the sampled loop** is the fundamental of the response to a
  sinusoidal force below fs/2 (the aliases are not counted), at the
  continuous open-loop peak, with the nominal actuator; on the design model
  (which has no disturbance input of its own) it is evaluated on the paper's
  SDOF object unless ``reduction_structure`` is given.
* **Model-free verdict.** Without a structure the verdict is the certificate of
  the implemented driving-point impedance (``Implementation.passivity``,
  :mod:`hinf_casadi.robust.sampled`): the deficit curve d(f) a structure's own
  damping must meet, from the harmonic (lifted) response of the sampled loop; the
  export carries it with the assumed floor and the chain and is not refused.
* **Design model or structure.** ``structure=None`` also computes alpha* on the
  design model, for information only, since that loop is not what runs: with y = a_v the loop
  gain |K P_v| exceeds 1 from about 250 Hz to beyond the 42 kHz virtual mode
  (it tends to D_K / m_v ~ 8), so a filter or delay destabilizes it unless fs
  is low enough for the filter to cut the loop early (benchmark: alpha* >= 1
  only in windows around 1-2 kHz, 0 at 10 kHz). With a structure (y = a_1,
  the paper's experiment) the loop gain above the band is small. The results
  say which model they are for; certify with ``structure=`` (CLI ``--sdof``).
* **SOS accuracy.** The cascade reproduces K_d to the rounding of its double
  coefficients: 2e-11 at 10 kHz; above about 40 kHz the poles crowd z = 1 and
  half an ulp of a1, a2 already changes the response by more than 1e-9, so
  that case is reported with a warning rather than claimed.
* **Quantization** rounds coefficients only (float32; Q15/Q31 with normalized
  numerators, an output gain and a common post-shift, CMSIS style); the
  rounding and overflow of signals inside the cascade are not modelled.
"""

from ..sampling import Butterworth, Sampled
from .discretize import quantize_sos, sos_to_ss
from .implementation import (
    BOX_POINTS_3X3,
    BoxSimulation,
    FsSweep,
    Implementation,
    QuantizationReport,
    implement,
    sweep_fs,
)

__all__ = ["BOX_POINTS_3X3", "BoxSimulation", "Butterworth", "Sampled", "FsSweep",
           "Implementation", "QuantizationReport", "implement", "quantize_sos", "sos_to_ss",
           "sweep_fs"]
