"""The README's deficit figure: what the DSP asks of the structure, against two structures.

The continuous passive order-2 design (beta* >= 1) implemented at 10 kHz with one
sample of delay and a 4th-order Butterworth at 2.5 kHz: its certified deficit d(f)
(``Implementation.passivity``) against the driving-point damping Re Z_s of (left) a
light single-mode structure at 1.5 kHz, 0.3 kg, zeta 0.5 % (a model) and (right) the
paper's plate twin sampled as a measured FRF with 1 % noise and a stated 1 degree phase
error. Writes ``deficit.png``/``.pdf`` to ``--out`` (default ./bench_out)::

    python benchmarks/deficit_figure.py [--update-results]
"""

from __future__ import annotations

import math
import os
import sys
import warnings

import numpy as np
from matplotlib.figure import Figure

import hinf_casadi as hc
from hinf_casadi.structures import PlateStructure, sample_frd

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _out import add_out_arguments, out_dir  # noqa: E402


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_out_arguments(ap)
    out = out_dir(ap.parse_args(argv))
    act = hc.ProofMassActuator.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    plant = hc.generalized_plant(act, hc.VirtualStructure.paper(), unc)
    d = hc.synthesize(plant, order=2, objective=hc.AddedDamping((100, 1000)),
                      constraints=[hc.Passivity()])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hc.HinfCasadiWarning)
        impl = hc.implement(d, fs=10e3, delay_samples=1, simulate=False,
                            antialias=hc.Butterworth(order=4, cutoff_hz=2500.0))
    rep = impl.passivity
    w = 2 * math.pi * 1500.0
    mode = hc.SDOFStructure(0.3, 0.3 * w * w, 2 * 0.005 * 0.3 * w)
    f = np.geomspace(0.1, 2e4, 4000)
    plate = hc.as_structure(sample_frd(PlateStructure.paper(), f, noise=0.01, seed=0))
    plate = type(plate)(plate.frd, label="plate twin, measured FRF", phase_error_deg=1.0)
    fig = Figure(figsize=(10.0, 8.5), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1)
    hc.plotting.plot_deficit(rep, structure=mode, ax=ax1)
    hc.plotting.plot_deficit(rep, structure=plate, ax=ax2)
    files = hc.plotting.save_figure(fig, out / "deficit")
    print(f"max deficit {rep.max_deficit_ns_per_m():.1f} N s/m at "
          f"{rep.critical_frequency_hz:.0f} Hz; {rep.check(mode).summary()}; "
          f"{rep.check(plate).summary()}; wrote {', '.join(files)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
