"""The ``design`` configuration: paper defaults, then a TOML file, then flags.

Every value remembers where it came from, so that an error names what the
user typed: ``--order 2.5; allowed: ...`` for a flag,
``design.toml: synthesis.order = 2.5; allowed: ...`` for a key of the file.

TOML sections and keys (units SI; the defaults are the paper's, Table 1 and
Section 3.2)::

    [actuator]           mass, stiffness, damping            (kg, N/m, N s/m)
    [virtual_structure]  mass, stiffness, damping
    [uncertainty]        enabled, stiffness_fraction, damping_fraction
                         (k_e / k_0 and c_e / c_0 of eq (10); 0.5 = +-50 %)
    [weights]            Q (s^2/m), R (1/N)
    [synthesis]          order ("full" or an integer), method, seed, options (table)
    [requirements]       objective ("hinf" or "added-damping"), band_hz ([f1, f2], Hz),
                         robust_stability, passivity (margins, or false), min_added_damping
                         (N s/m, or false), max_pole_hz (Hz, or false), strictly_proper,
                         structure_damping (N s/m the structure brings: the passivity
                         floor, 0 = none), damping_above_hz (Hz where it applies, or
                         false: every frequency)
                         (fixed order only; see hinf_casadi.synthesize)
    [dsp]                enabled (design for the implementation), fs (Hz),
                         delay_samples, antialias_order (0: no filter),
                         antialias_cutoff_hz (Hz, or false: fs/4), filter_position
                         ("input" or "output"), prewarp_hz (Hz, or false);
                         see hinf_casadi.Sampled
    [check]              enabled, grid ([NK, NC])
    [output]             out, name, overwrite

``uncertainty.stiffness`` and ``uncertainty.damping`` (the old names of the
fractions, easily mistaken for k_e in N/m) are still read, with a deprecation
note, until hinf_casadi 0.3.
"""

from __future__ import annotations

import inspect
import math
import os
from dataclasses import dataclass, field

from .. import _validate as v
from ..exceptions import ParameterError

__all__ = ["UsageError", "DesignConfig", "DesignInputs", "paper_defaults", "resolve",
           "build_inputs", "dsp_chain", "FLAGS"]


class UsageError(Exception):
    """A usage or input error: exit code 2, reported as one line."""


#: argparse dest -> (section, key, flag) of the value flags of ``design``
FLAGS = {
    "actuator_mass": ("actuator", "mass", "--actuator-mass"),
    "actuator_stiffness": ("actuator", "stiffness", "--actuator-stiffness"),
    "actuator_damping": ("actuator", "damping", "--actuator-damping"),
    "vs_mass": ("virtual_structure", "mass", "--vs-mass"),
    "vs_stiffness": ("virtual_structure", "stiffness", "--vs-stiffness"),
    "vs_damping": ("virtual_structure", "damping", "--vs-damping"),
    "uncertainty_stiffness": ("uncertainty", "stiffness_fraction", "--uncertainty-stiffness"),
    "uncertainty_damping": ("uncertainty", "damping_fraction", "--uncertainty-damping"),
    "Q": ("weights", "Q", "--Q"),
    "R": ("weights", "R", "--R"),
    "order": ("synthesis", "order", "--order"),
    "method": ("synthesis", "method", "--method"),
    "seed": ("synthesis", "seed", "--seed"),
    "grid": ("check", "grid", "--grid"),
    "objective": ("requirements", "objective", "--objective"),
    "band": ("requirements", "band_hz", "--band"),
    "robust_stability": ("requirements", "robust_stability", "--robust-stability"),
    "passivity": ("requirements", "passivity", "--passivity"),
    "min_added_damping": ("requirements", "min_added_damping", "--min-added-damping"),
    "max_pole_hz": ("requirements", "max_pole_hz", "--max-pole-hz"),
    "structure_damping": ("requirements", "structure_damping", "--structure-damping"),
    "damping_above": ("requirements", "damping_above_hz", "--damping-above"),
    "fs": ("dsp", "fs", "--fs"),
    "delay_samples": ("dsp", "delay_samples", "--delay-samples"),
    "antialias_order": ("dsp", "antialias_order", "--antialias-order"),
    "antialias_cutoff": ("dsp", "antialias_cutoff_hz", "--antialias-cutoff"),
    "out": ("output", "out", "--out"),
    "name": ("output", "name", "--name"),
}

#: switches: argparse dest -> (section, key, value set, flag)
SWITCHES = {
    "no_uncertainty": ("uncertainty", "enabled", False, "--no-uncertainty"),
    "no_check": ("check", "enabled", False, "--no-check"),
    "overwrite": ("output", "overwrite", True, "--overwrite"),
    "strictly_proper": ("requirements", "strictly_proper", True, "--strictly-proper"),
    "dsp_enabled": ("dsp", "enabled", True, "--dsp"),
}

#: values of requirements.objective
OBJECTIVES = ("hinf", "added-damping")

#: old TOML keys still read (until 0.3): (section, old key) -> new key
DEPRECATED_KEYS = {
    ("uncertainty", "stiffness"): "stiffness_fraction",
    ("uncertainty", "damping"): "damping_fraction",
}

_ORDER_WORDS = ("full", "none", "")
_FULL_METHODS = ("auto", "riccati", "lmi")
_FIXED_METHODS = ("auto", "casadi")


def paper_defaults() -> dict:
    """The paper's design settings as configuration sections (a fresh copy).

    Returns
    -------
    dict
        ``{section: {key: value}}`` with the sections listed in the module
        docstring.
    """
    from ..models import ProofMassActuator, VirtualStructure
    from ..plant import generalized_plant

    act, vs = ProofMassActuator.paper(), VirtualStructure.paper()
    weights = inspect.signature(generalized_plant).parameters  # their defaults: the paper's
    return {
        "actuator": {"mass": act.mass, "stiffness": act.stiffness, "damping": act.damping},
        "virtual_structure": {"mass": vs.mass, "stiffness": vs.stiffness,
                              "damping": vs.damping},
        "uncertainty": {"enabled": True, "stiffness_fraction": 0.5, "damping_fraction": 0.5},
        "weights": {"Q": weights["Q"].default, "R": weights["R"].default},
        "synthesis": {"order": "full", "method": "auto", "seed": 0, "options": {}},
        "requirements": {"objective": "hinf", "band_hz": [100.0, 1000.0],
                         "robust_stability": False, "passivity": False,
                         "min_added_damping": False, "max_pole_hz": False,
                         "strictly_proper": False, "structure_damping": 0.0,
                         "damping_above_hz": False},
        "dsp": {"enabled": False, "fs": 10000.0, "delay_samples": 1, "antialias_order": 4,
                "antialias_cutoff_hz": False, "filter_position": "input",
                "prewarp_hz": False},
        "check": {"enabled": True, "grid": [41, 41]},
        "output": {"out": "out", "name": "", "overwrite": False},
    }


@dataclass
class DesignConfig:
    """Resolved settings of ``design`` with the origin of each value.

    Attributes
    ----------
    values : dict
        ``{section: {key: value}}``.
    origin : dict
        ``{(section, key): label}``: the flag (``"--order"``), the file key
        (``"c.toml: synthesis.order"``) or ``None`` for a default.
    notes : list of str
        Deprecation notes to show the user (one line each).
    """

    values: dict
    origin: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    def __getitem__(self, section: str) -> dict:
        return self.values[section]

    def describe(self, section: str, key: str, value=None) -> str:
        """``--flag VALUE``, ``FILE: section.key = VALUE`` or ``section.key = VALUE``."""
        value = self.values[section][key] if value is None else value
        label = self.origin.get((section, key))
        if label is not None and label.startswith("--"):
            text = " ".join(map(str, value)) if isinstance(value, (list, tuple)) else value
            return f"{label} {text}"
        return f"{label or f'{section}.{key}'} = {value!r}"

    def error(self, section: str, key: str, allowed: str, value=None) -> UsageError:
        """A :class:`UsageError` naming the value's origin, the value and what is allowed."""
        return UsageError(f"{self.describe(section, key, value)}; allowed: {allowed}")


# --------------------------------------------------------------------------- reading


def load_toml(path: str) -> dict:
    """Read a TOML file; any failure is a one-line :class:`UsageError`.

    Parameters
    ----------
    path : str
        The ``--config`` file.

    Returns
    -------
    dict
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10: the tomli backport is a dependency there
        import tomli as tomllib
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise UsageError(f"config file {path!r} does not exist") from None
    except OSError as exc:
        raise UsageError(f"cannot read config file {path!r}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise UsageError(f"config file {path!r} is not valid TOML: {exc}") from None


def _merge_file(cfg: DesignConfig, user: dict, source: str) -> None:
    values = cfg.values
    for section, table in user.items():
        if section not in values:
            raise UsageError(f"{source}: unknown section [{section}]; allowed: "
                             f"{', '.join(sorted(values))}")
        if not isinstance(table, dict):
            raise UsageError(f"{source}: [{section}] must be a table, got {table!r}")
        for key, val in table.items():
            new = DEPRECATED_KEYS.get((section, key))
            if new is not None:
                if new in table:
                    raise UsageError(f"{source}: both {section}.{key} (deprecated) and "
                                     f"{section}.{new} are set; keep {section}.{new}")
                cfg.notes.append(f"{source}: {section}.{key} is deprecated (it is the "
                                 f"fraction, not the error in SI units); write "
                                 f"{section}.{new} (the old key is read until hinf_casadi 0.3)")
                key = new
            elif key not in values[section]:
                raise UsageError(f"{source}: unknown key {section}.{key}; allowed: "
                                 f"{', '.join(sorted(values[section]))}")
            values[section][key] = val
            cfg.origin[(section, key)] = f"{source}: {section}.{key}"


def resolve(args) -> DesignConfig:
    """Paper defaults, overridden by ``--config FILE.toml``, overridden by flags; type-checked.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed ``design`` arguments.

    Returns
    -------
    DesignConfig
        Types checked; ranges that need the plant (the order) are checked by
        :func:`build_inputs`.

    Raises
    ------
    UsageError
        Unreadable or invalid TOML, unknown keys, values of the wrong type.
    """
    cfg = DesignConfig(paper_defaults())
    if getattr(args, "config", None):
        _merge_file(cfg, load_toml(args.config), args.config)
    for dest, (section, key, flag) in FLAGS.items():
        val = getattr(args, dest, None)
        if val is not None:
            cfg.values[section][key] = list(val) if isinstance(val, tuple) else val
            cfg.origin[(section, key)] = flag
    for dest, (section, key, value, flag) in SWITCHES.items():
        if getattr(args, dest, False):
            cfg.values[section][key] = value
            cfg.origin[(section, key)] = flag
    _check_types(cfg)
    if not cfg["uncertainty"]["enabled"]:
        for key in ("stiffness_fraction", "damping_fraction"):
            if cfg.origin.get(("uncertainty", key)):
                cfg.notes.append(f"{cfg.origin[('uncertainty', key)]} is not used: the plant "
                                 "has no uncertainty channels (uncertainty disabled)")
    return cfg


def _check_types(cfg: DesignConfig) -> None:
    def number(section, key):
        val = cfg[section][key]
        if isinstance(val, bool) or not isinstance(val, (int, float)):
            raise cfg.error(section, key, "a number")

    def expect(section, key, kind, what):
        if not isinstance(cfg[section][key], kind):
            raise cfg.error(section, key, what)

    for section in ("actuator", "virtual_structure"):
        for key in ("mass", "stiffness", "damping"):
            number(section, key)
    number("weights", "Q")
    number("weights", "R")
    for key, of in (("stiffness_fraction", "k_0"), ("damping_fraction", "c_0")):
        number("uncertainty", key)
        x = cfg["uncertainty"][key]
        if not (math.isfinite(x) and 0 <= x < 1):
            raise cfg.error("uncertainty", key, f"a fraction of {of} in [0, 1) (0.5 = +-50 %)")
    _check_requirements(cfg)
    _check_dsp(cfg)
    for section, key in (("uncertainty", "enabled"), ("check", "enabled"),
                         ("output", "overwrite"), ("requirements", "strictly_proper")):
        expect(section, key, bool, "true or false")
    try:
        cfg["synthesis"]["seed"] = v.integer("seed", cfg["synthesis"]["seed"], 0)
    except ParameterError:
        raise cfg.error("synthesis", "seed", "an integer >= 0") from None
    expect("synthesis", "method", str, "a string")
    expect("synthesis", "options", dict, "a table of synthesis options")
    grid = cfg["check"]["grid"]
    if (not isinstance(grid, list) or len(grid) != 2
            or not all(isinstance(g, int) and not isinstance(g, bool) and g >= 2 for g in grid)):
        raise cfg.error("check", "grid", "two integers >= 2 (points along Delta_k, Delta_c)")
    for key in ("out", "name"):
        expect("output", key, str, "a string")
    name = cfg["output"]["name"]
    if os.sep in name or (os.altsep and os.altsep in name) or name in (".", ".."):
        raise cfg.error("output", "name", "a plain file name (use --out for the directory)")


def _check_requirements(cfg: DesignConfig) -> None:
    req = cfg["requirements"]
    if req["objective"] not in OBJECTIVES:
        raise cfg.error("requirements", "objective", " or ".join(map(repr, OBJECTIVES)))
    band = req["band_hz"]
    if (not isinstance(band, list) or len(band) != 2
            or not all(isinstance(f, (int, float)) and not isinstance(f, bool) for f in band)
            or not (math.isfinite(band[1]) and 0 < band[0] < band[1])):
        raise cfg.error("requirements", "band_hz", "two frequencies 0 < f1 < f2 in Hz")
    sd = req["structure_damping"]
    if isinstance(sd, bool) or not isinstance(sd, (int, float)) or not math.isfinite(sd) \
            or sd < 0:
        raise cfg.error("requirements", "structure_damping", "a damping >= 0 in N s/m")
    for key, allowed in (("robust_stability", "a margin > 0 (1 = the whole box) or false"),
                         ("damping_above_hz", "a frequency > 0 in Hz, or false"),
                         ("passivity", "a margin > 0 (1 = the whole box) or false"),
                         ("min_added_damping", "a damping in N s/m, or false"),
                         ("max_pole_hz", "a frequency > 0 in Hz, or false")):
        val = req[key]
        if val is False:
            continue
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val) \
                or (key != "min_added_damping" and val <= 0):
            raise cfg.error("requirements", key, allowed)


def requirement_objects(cfg: DesignConfig) -> tuple[object, list]:
    """The objective and the hard constraints the ``[requirements]`` settings ask for.

    Parameters
    ----------
    cfg : DesignConfig

    Returns
    -------
    objective : Requirement or None
        ``None`` for the default (the paper's H-infinity objective).
    constraints : list of Requirement
    """
    from ..synthesis import requirements as rq

    req = cfg["requirements"]
    band = tuple(float(f) for f in req["band_hz"])
    least = None if req["min_added_damping"] is False else float(req["min_added_damping"])
    objective = None
    if req["objective"] == "added-damping":  # a minimum then bounds the objective itself
        objective, least = rq.AddedDamping(band, at_least=least), None
    constraints = []
    if req["robust_stability"] is not False:
        constraints.append(rq.RobustStability(margin=float(req["robust_stability"])))
    above = None if req["damping_above_hz"] is False else float(req["damping_above_hz"])
    if req["passivity"] is not False:
        constraints.append(rq.Passivity(margin=float(req["passivity"]),
                                        structure_damping_ns_per_m=float(
                                            req["structure_damping"]),
                                        above_hz=above))
    if least is not None:
        constraints.append(rq.AddedDamping(band, at_least=least))
    if req["max_pole_hz"] is not False:
        constraints.append(rq.MaxPoleFrequency(float(req["max_pole_hz"])))
    if req["strictly_proper"]:
        constraints.append(rq.StrictlyProper())
    return objective, constraints


def _check_dsp(cfg: DesignConfig) -> None:
    d = cfg["dsp"]
    if not isinstance(d["enabled"], bool):
        raise cfg.error("dsp", "enabled", "true or false")
    for key, allowed, low in (("fs", "a sample rate > 0 in Hz", 0.0),
                              ("antialias_cutoff_hz", "a cutoff > 0 in Hz, or false", 0.0),
                              ("prewarp_hz", "a frequency > 0 in Hz, or false", 0.0)):
        val = d[key]
        if val is False and key != "fs":
            continue
        if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val) \
                or val <= low:
            raise cfg.error("dsp", key, allowed)
    for key, lo in (("delay_samples", 0), ("antialias_order", 0)):
        val = d[key]
        if isinstance(val, bool) or not isinstance(val, int) or val < lo:
            raise cfg.error("dsp", key, f"an integer >= {lo}")
    if d["filter_position"] not in ("input", "output"):
        raise cfg.error("dsp", "filter_position", "'input' (before the ADC) or 'output' "
                        "(after the DAC)")


def dsp_chain(cfg: DesignConfig):
    """The :class:`~hinf_casadi.Sampled` chain of ``[dsp]`` (None when not enabled).

    Parameters
    ----------
    cfg : DesignConfig

    Returns
    -------
    Sampled or None

    Raises
    ------
    UsageError
        A value the chain rejects (e.g. a cutoff at or above fs/2), naming the key.
    """
    from ..sampling import Butterworth, Sampled

    d = cfg["dsp"]
    if not d["enabled"]:
        return None
    filt = None
    if d["antialias_order"] > 0:
        fc = d["antialias_cutoff_hz"]
        filt = Butterworth(d["antialias_order"], cutoff_hz=None if fc is False else float(fc))
    try:
        return Sampled(float(d["fs"]), d["delay_samples"], antialias=filt,
                       filter_position=d["filter_position"],
                       prewarp_hz=None if d["prewarp_hz"] is False else float(d["prewarp_hz"]))
    except ParameterError as exc:
        raise UsageError(f"[dsp] ({cfg.describe('dsp', 'fs')}): {exc}") from None


def _asked(cfg: DesignConfig) -> str | None:
    """The first requirement setting that differs from the default (for error messages)."""
    defaults = paper_defaults()["requirements"]
    for key, val in cfg["requirements"].items():
        if val != defaults[key] and key != "band_hz":
            return cfg.describe("requirements", key)
    return None


# --------------------------------------------------------------------------- building


@dataclass(frozen=True)
class DesignInputs:
    """What ``design`` synthesizes: the models, the plant and the synthesis call.

    Attributes
    ----------
    actuator : ProofMassActuator
    vs : VirtualStructure
    uncertainty : ActuatorUncertainty or None
        ``None`` for the Controller 1 plant (``--no-uncertainty``).
    plant : GeneralizedPlant
    order : int or None
        ``None`` for full order.
    method : str
    seed : int
    options : dict
        Extra keyword options of :func:`hinf_casadi.synthesize`.
    objective : Requirement or None
        ``None``: the paper's H-infinity objective.
    constraints : tuple of Requirement
    dsp : Sampled or None
        The chain to design for (``[dsp] enabled = true``).
    """

    actuator: object
    vs: object
    uncertainty: object
    plant: object
    order: int | None
    method: str
    seed: int
    options: dict
    objective: object = None
    constraints: tuple = ()
    dsp: object = None


def _order(cfg: DesignConfig, nstates: int) -> int | None:
    raw = cfg["synthesis"]["order"]
    if isinstance(raw, str) and raw.strip().lower() in _ORDER_WORDS:
        return None
    allowed = f"'full' or an integer in [0, {nstates}] (the plant order)"
    value = raw
    if isinstance(raw, str):
        try:
            value = float(raw.strip())
        except ValueError:
            raise cfg.error("synthesis", "order", allowed) from None
    try:
        return v.integer("order", value, 0, nstates)
    except ParameterError:
        raise cfg.error("synthesis", "order", allowed) from None


def _method(cfg: DesignConfig, order: int | None) -> str:
    method = cfg["synthesis"]["method"]
    allowed = ("'auto', 'riccati' or 'lmi' at full order; 'auto' or 'casadi' (the "
               "fixed-order NLP) with an integer order")
    if method not in (_FULL_METHODS if order is None else _FIXED_METHODS):
        raise cfg.error("synthesis", "method", allowed)
    return method


def build_inputs(cfg: DesignConfig) -> DesignInputs:
    """Build the models and the generalized plant; check the order and the method.

    Parameters
    ----------
    cfg : DesignConfig
        From :func:`resolve`.

    Returns
    -------
    DesignInputs

    Raises
    ------
    ParameterError
        A physical value out of range (the model constructors name it).
    UsageError
        An order that is not 'full' or an integer in [0, plant order], a
        method that does not go with the order, or requirements at full order.
    """
    from ..models import ProofMassActuator, VirtualStructure
    from ..plant import generalized_plant
    from ..uncertainty import ActuatorUncertainty

    act = ProofMassActuator(**cfg["actuator"])
    vs = VirtualStructure(**cfg["virtual_structure"])
    unc = None
    if cfg["uncertainty"]["enabled"]:
        unc = ActuatorUncertainty.fraction(act, cfg["uncertainty"]["stiffness_fraction"],
                                           cfg["uncertainty"]["damping_fraction"])
    plant = generalized_plant(act, vs, unc, Q=cfg["weights"]["Q"], R=cfg["weights"]["R"])
    order = _order(cfg, plant.nstates)
    method = _method(cfg, order)
    asked = _asked(cfg)
    if asked is not None and order is None:
        raise UsageError(f"{asked}; allowed only with an integer --order (requirements are "
                         "solved by the fixed-order NLP)")
    objective, constraints = requirement_objects(cfg)
    chain = dsp_chain(cfg)
    if chain is not None and order is None:
        raise UsageError(f"{cfg.describe('dsp', 'enabled')}; allowed only with an integer "
                         "--order (a design for the implementation is a fixed-order NLP)")
    return DesignInputs(act, vs, unc, plant, order, method, cfg["synthesis"]["seed"],
                        dict(cfg["synthesis"]["options"]), objective, tuple(constraints),
                        chain)
