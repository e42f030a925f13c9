"""Main job on the paper's defaults (grows with the toolkit)."""

from __future__ import annotations

import hinf_casadi as hc


def main() -> None:
    act = hc.ProofMassActuator.paper()
    vs = hc.VirtualStructure.paper()
    unc = hc.ActuatorUncertainty.fraction(act, 0.5, 0.5)
    f_lo, f_hi = hc.valid_band(act, vs)
    print(f"actuator: m0={act.mass} kg, k0={act.stiffness} N/m, c0={act.damping} N s/m "
          f"({act.natural_frequency_hz:.2f} Hz)")
    print(f"virtual structure: mv={vs.mass} kg, kv={vs.stiffness} N/m")
    print(f"valid band of eq (9): {f_lo:.2f} Hz - {f_hi / 1e3:.2f} kHz")
    for name, unc_ in (("Controller 1", None), ("Controller 2", unc)):
        g = hc.generalized_plant(act, vs, unc_)
        print(f"{name} plant: {g.nstates} states, inputs {list(g.system.input_labels)}, "
              f"outputs {list(g.system.output_labels)}")


if __name__ == "__main__":
    main()
