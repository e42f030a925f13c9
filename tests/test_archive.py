"""HDF5 design archive: round trips, atomic saves, bad files."""

from __future__ import annotations

import dataclasses
import datetime as dt
import math
import os
import signal
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import control as ct
import h5py
import numpy as np
import pytest
from _designs import paper_design

import hinf_casadi as hc
from hinf_casadi import _atomic as atomic
from hinf_casadi.exceptions import ArchiveError
from hinf_casadi.io import archive, h5codec
from hinf_casadi.io.archive import (
    SCHEMA_VERSION,
    ArchiveExistsError,
    load_archive,
    load_design,
    save_design,
)
from hinf_casadi.lft import frf
from hinf_casadi.paper import PaperFRF, paper_frf
from hinf_casadi.scaling import PlantScaling

# ----------------------------------------------------------------------------- helpers


def same(a, b, where="value"):
    """Recursive exact equality (NaN == NaN, types of containers preserved)."""
    if isinstance(a, float) and isinstance(b, float):
        assert (math.isnan(a) and math.isnan(b)) or a == b, f"{where}: {a!r} != {b!r}"
        assert math.copysign(1, a) == math.copysign(1, b), f"{where}: sign of zero differs"
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), f"{where}: {type(b)} is not an array"
        assert a.dtype == b.dtype and a.shape == b.shape, f"{where}: {a.dtype}{a.shape}"
        np.testing.assert_array_equal(a, b, err_msg=where)
    elif isinstance(a, (list, tuple)):
        assert type(a) is type(b) and len(a) == len(b), f"{where}: {a!r} vs {b!r}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            same(x, y, f"{where}[{i}]")
    elif isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), f"{where}: keys {list(a)} {list(b)}"
        for k in a:
            same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, ct.StateSpace):
        same_ss(a, b, where)
    elif dataclasses.is_dataclass(a):
        assert type(a) is type(b), f"{where}: {type(a)} vs {type(b)}"
        for f in dataclasses.fields(a):
            same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    else:
        assert type(a) is type(b) and a == b, f"{where}: {a!r} != {b!r}"


def same_ss(a: ct.StateSpace, b: ct.StateSpace, where="sys"):
    assert isinstance(b, ct.StateSpace), where
    for m in "ABCD":
        np.testing.assert_array_equal(np.asarray(getattr(a, m)), np.asarray(getattr(b, m)),
                                      err_msg=f"{where}.{m}")
    assert list(a.input_labels) == list(b.input_labels)
    assert list(a.output_labels) == list(b.output_labels)
    assert list(a.state_labels) == list(b.state_labels)
    assert a.name == b.name and a.dt == b.dt


@pytest.fixture(scope="module")
def design():
    """The paper's Controller 2 design, with extra settings of the kinds other paths store."""
    d = paper_design()
    _, sc = hc.scaling.scale_plant(d.plant, time_scale=1e4, u_scale=1e-3, y_scale=1e5)
    return dataclasses.replace(d, settings={
        **d.settings,
        "plant_scaling": sc,
        "ipopt": {"tol": 1e-8, "print_level": 0, "mu_strategy": "adaptive"},
        "restarts": 8,
    })


@pytest.fixture(scope="module")
def saved(design, tmp_path_factory):
    path = tmp_path_factory.mktemp("arch") / "c2.h5"
    save_design(path, design)
    return path


# ----------------------------------------------------------------------------- round trip


def test_round_trip_equal_everything(design, saved):
    d2 = load_design(saved)
    same(design, d2, "design")
    # the plant's own models come back as equal frozen dataclasses
    assert d2.plant.actuator == hc.ProofMassActuator.paper()
    assert d2.plant.vs == hc.VirtualStructure.paper()
    assert d2.plant.uncertainty == design.plant.uncertainty
    assert isinstance(d2.settings["plant_scaling"], PlantScaling)
    assert d2.closed_loop_poles.dtype == np.complex128
    assert d2.success == design.success and d2.summary() == design.summary()


def test_round_trip_controller_frequency_response_and_certificate(design, saved):
    d2 = load_design(saved)
    w = np.logspace(0, 6, 301)
    np.testing.assert_array_equal(frf(d2.controller, w), frf(design.controller, w))
    # the reloaded plant and controller reproduce the certified gamma (rel. 1e-9)
    from hinf_casadi.norms import hinf_norm

    gamma, _ = hinf_norm(d2.plant.closed_loop(d2.controller))
    assert math.isfinite(gamma)
    assert gamma == pytest.approx(design.gamma, rel=1e-9)


def test_scaled_plant_meta_round_trip(design, tmp_path):
    """GeneralizedPlant.meta['scaling'] (a PlantScaling of arrays) survives."""
    gs, sc = hc.scaling.scale_plant(design.plant, time_scale=1e4, u_scale=1e-3, y_scale=1e5)
    d = dataclasses.replace(design, plant=gs)
    save_design(tmp_path / "s.h5", d, frf=False)
    d2 = load_design(tmp_path / "s.h5")
    same(d, d2)
    assert isinstance(d2.plant.meta["scaling"], PlantScaling)
    np.testing.assert_array_equal(d2.plant.meta["scaling"].state_scale, sc.state_scale)


@pytest.mark.parametrize(("gamma", "bound", "peak"), [
    (math.inf, None, math.nan),          # unstable candidate
    (math.nan, -math.inf, math.inf),
    (0.0, -0.0, 0.0),
])
def test_non_finite_gamma_round_trip(design, tmp_path, gamma, bound, peak):
    d = dataclasses.replace(design, gamma=gamma, gamma_claimed=bound, peak_frequency_hz=peak,
                            stable=not math.isinf(gamma))
    save_design(tmp_path / "g.h5", d, frf=False)
    d2 = load_design(tmp_path / "g.h5")
    same(d, d2)
    assert d2.success == d.success


GENERIC_VALUES = {
    "none": None,
    "true": True,
    "np_bool": np.bool_(False),
    "int": -7,
    "big_int": 2**62,
    "np_int": np.int32(12),
    "float": 1.5e-300,
    "neg_zero": -0.0,
    "nan": math.nan,
    "inf": math.inf,
    "ninf": -math.inf,
    "complex": complex(1.0, -math.inf),
    "str": "Ωμ² – unicode ✓",
    "empty_str": "",
    "f64": np.array([[1.0, np.nan], [np.inf, -np.inf]]),
    "f32": np.arange(5, dtype=np.float32),
    "c128": np.array([-1 + 2j, np.nan + 1j, complex(0, np.inf)]),
    "i8": np.array([-1, 2], dtype=np.int8),
    "u16": np.array([[7]], dtype=np.uint16),
    "bool_arr": np.array([True, False, True]),
    "empty_2d": np.zeros((0, 3)),
    "empty_sq": np.zeros((0, 0)),
    "zero_d": np.array(3.25),
    "ustr_arr": np.array(["w_e", "w", "u"]),
    "list": [1, "a", None, [2.0, (3, 4)]],
    "tuple": (1.0, "x"),
    "empty_list": [],
    "empty_tuple": (),
    "nested": {"a/b": {"": 1, ".": 2, "x y": [np.ones(2)]}, "0": "zero key"},
    "empty_dict": {},
    "statespace": ct.ss([[-1.0, 2.0], [0.0, -3.0]], [[1.0], [0.0]], [[1.0, 1.0]], [[0.5]],
                        inputs=["in"], outputs=["out"], states=["s1", "s2"], name="G"),
    "static_ss": ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[1.0, -2.0]],
                       inputs=["a", "b"], outputs=["c"], name="static"),
    "dataclass": hc.ActuatorUncertainty(1759.0, 0.593),
}


def test_generic_values_round_trip(design, tmp_path):
    d = dataclasses.replace(design, settings=dict(GENERIC_VALUES))
    save_design(tmp_path / "v.h5", d, frf=False)
    d2 = load_design(tmp_path / "v.h5")
    back = d2.settings
    assert list(back) == list(GENERIC_VALUES)
    for key, val in GENERIC_VALUES.items():
        if isinstance(val, np.bool_):
            assert back[key] is False
        elif isinstance(val, np.integer):
            assert back[key] == int(val) and type(back[key]) is int
        else:
            same(val, back[key], key)


def test_static_controller_round_trip(design, tmp_path):
    K0 = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[-0.25]],
               inputs=["y'"], outputs=["u"], name="K0")
    d = dataclasses.replace(design, controller=K0, order=0)
    save_design(tmp_path / "k0.h5", d)
    a = load_archive(tmp_path / "k0.h5")
    same(d, a.design)
    assert a.design.controller.nstates == 0
    assert a.frf is not None and a.frf.closed_loop.shape == a.frf.open_loop.shape


# ----------------------------------------------------------------------------- contents


def test_file_is_self_describing(saved):
    """Units, provenance, creation time, and no opaque (pickled) data anywhere."""
    with h5py.File(saved, "r") as f:
        assert f.attrs["format"] == archive.FORMAT
        assert int(f.attrs["schema_version"]) == SCHEMA_VERSION
        created = dt.datetime.fromisoformat(str(f.attrs["created_utc"]))
        assert created.utcoffset() == dt.timedelta(0)
        age = dt.datetime.now(dt.timezone.utc) - created
        assert dt.timedelta(0) <= age < dt.timedelta(hours=1)
        prov = f["provenance"].attrs
        assert prov["numpy"] == np.__version__
        assert prov["h5py"] == h5py.__version__
        assert prov["hinf_casadi"] == hc.__version__
        assert f["design/plant/actuator/mass"].attrs["units"] == "kg"
        assert f["design/plant/actuator/stiffness"].attrs["units"] == "N/m"
        assert f["design/plant/uncertainty/damping"].attrs["units"] == "N s/m"
        assert f["design/peak_frequency_hz"].attrs["units"] == "Hz"
        assert f["design/closed_loop_poles"].attrs["units"] == "rad/s"
        assert f["frf/frequency_hz"].attrs["units"] == "Hz"
        assert f["frf/closed_loop"].attrs["units"] == "(m/s^2)/N"
        assert f["design/controller/A"].dtype == np.float64

        def check(name, node):
            assert "kind" in node.attrs, f"{name} has no kind"
            if isinstance(node, h5py.Dataset) and node.shape is not None:
                assert node.dtype.kind != "V" or node.dtype.names == ("r", "i"), name
                if node.dtype.kind == "O":
                    assert h5py.check_string_dtype(node.dtype) is not None, name

        f.visititems(check)
    for mod in (archive, h5codec, atomic):
        with open(mod.__file__, encoding="utf-8") as fh:
            assert "import pickle" not in fh.read()


def test_stored_frf_matches_lft_identity(design, saved):
    """Closed-loop FRF = G_ff + G_fu K (1 - G_yu K)^-1 G_yf, from separate responses."""
    resp = load_archive(saved).frf
    assert isinstance(resp, PaperFRF)
    np.testing.assert_array_equal(resp.errors, [[0.0, 0.0], [0.5, -0.5]])
    idx = np.arange(0, resp.frequency_hz.size, 25)
    w = 2 * np.pi * resp.frequency_hz[idx]
    Kw = frf(design.controller, w)[:, 0, 0]
    for i, (erk, erc) in enumerate(resp.errors):
        G = hc.actual_system(resp.structure, resp.actuator.with_errors(erk, erc))
        Gw = frf(G, w)  # (nw, 1, 2): [f, u] -> a_1
        gf, gu = Gw[:, 0, 0], Gw[:, 0, 1]
        expect = gf + gu * Kw / (1.0 - gu * Kw) * gf
        np.testing.assert_allclose(resp.open_loop[i, idx], gf, rtol=1e-9)
        np.testing.assert_allclose(resp.closed_loop[i, idx], expect, rtol=1e-6)
    # recomputing gives identical numbers
    again = paper_frf(design.controller, actuator=design.plant.actuator)
    np.testing.assert_array_equal(again.closed_loop, resp.closed_loop)
    np.testing.assert_array_equal(again.closed_loop_stable, resp.closed_loop_stable)


def test_open_loop_peak_near_structure_resonance(saved):
    """Without control the FRF peaks near the SDOF object's 145 Hz (Section 4.1)."""
    frf = load_archive(saved).frf
    f_peak = frf.frequency_hz[np.argmax(np.abs(frf.open_loop[0]))]
    assert 120.0 < f_peak < 150.0


# ----------------------------------------------------------------------------- robustness report


@dataclass(frozen=True)
class _Report:
    """Stand-in report with the field types of a robustness report."""

    delta_k: np.ndarray
    delta_c: np.ndarray
    abscissa: np.ndarray
    margin: float
    critical: tuple
    robust: bool
    note: str


def test_robustness_report_round_trip(design, tmp_path, monkeypatch):
    monkeypatch.setattr(h5codec, "_REGISTERED", {})
    rep = _Report(np.linspace(-1, 1, 5), np.linspace(-1, 1, 3), np.full((5, 3), -2.5),
                  math.inf, (1.0, -1.0), True, "ok")
    with pytest.raises(TypeError, match="allowed: a report the archive stores"):
        save_design(tmp_path / "r.h5", design, robustness=rep)
    assert not (tmp_path / "r.h5").exists()
    h5codec.register_dataclass(_Report)
    save_design(tmp_path / "r.h5", design, robustness=rep, frf=False)
    a = load_archive(tmp_path / "r.h5")
    same(rep, a.robustness, "robustness")
    assert a.frf is None


def test_real_robustness_report_round_trip(design, tmp_path):
    """A RobustnessReport (arrays, tuples, nested dataclasses, NaN) round-trips exactly."""
    from hinf_casadi import RobustnessReport, robustness

    rep = robustness(design, structure=hc.SDOFStructure.paper(), grid=(5, 4))
    assert isinstance(rep, RobustnessReport)
    save_design(tmp_path / "rr.h5", design, robustness=rep, frf=False)
    a = load_archive(tmp_path / "rr.h5")
    same(rep, a.robustness, "robustness")
    assert a.robustness.certified == rep.certified
    assert a.robustness.summary() == rep.summary()
    with h5py.File(tmp_path / "rr.h5", "r") as f:
        assert f["robustness"].attrs["class"] == "hinf_casadi.robust.report:RobustnessReport"
        assert f["robustness/critical_frequency_hz"].attrs["units"] == "Hz"
        assert f["robustness/max_real_part"].attrs["units"] == "rad/s"


def test_unstorable_value_names_its_path_and_writes_nothing(design, tmp_path):
    d = dataclasses.replace(design, settings={"callback": print})
    with pytest.raises(TypeError, match=r"design\.settings\['callback'\]"):
        save_design(tmp_path / "x.h5", d)
    d = dataclasses.replace(design, settings={1: "int key"})
    with pytest.raises(TypeError, match="only string keys"):
        save_design(tmp_path / "x.h5", d)
    assert os.listdir(tmp_path) == []


def test_register_rejects_non_frozen():
    @dataclass
    class Mutable:
        x: float

    with pytest.raises(TypeError, match="frozen"):
        h5codec.register_dataclass(Mutable)


# ----------------------------------------------------------------------------- clobbering


def test_existing_file_is_never_clobbered(design, saved, tmp_path):
    target = tmp_path / "keep.h5"
    target.write_bytes(saved.read_bytes())
    before = target.read_bytes()
    d = dataclasses.replace(design, gamma=math.inf)
    with pytest.raises(ArchiveExistsError, match="overwrite=True") as exc:
        save_design(target, d)
    assert isinstance(exc.value, FileExistsError) and isinstance(exc.value, ArchiveError)
    assert target.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["keep.h5"]
    save_design(target, d, overwrite=True, frf=False)
    assert load_design(target).gamma == math.inf
    assert sorted(os.listdir(tmp_path)) == ["keep.h5"]


def test_missing_directory(design, tmp_path):
    with pytest.raises(ArchiveError, match="does not exist"):
        save_design(tmp_path / "nope" / "d.h5", design)


def test_save_rejects_non_design(tmp_path):
    with pytest.raises(TypeError, match="Design"):
        save_design(tmp_path / "d.h5", {"gamma": 1.0})


_KILL_SCRIPT = textwrap.dedent("""
    import sys, time
    from hinf_casadi import _atomic as atomic
    from hinf_casadi.io import archive
    src, target, stage = sys.argv[1:4]
    d = archive.load_design(src)
    def hook(s, tmp):
        if s == stage:
            print("READY", tmp, flush=True)
            time.sleep(120)
    atomic._test_hook = hook
    archive.save_design(target, d, overwrite=True)
    print("NOT KILLED", flush=True)
""")


@pytest.mark.parametrize("stage", ["partial", "written"])
def test_writer_killed_mid_save_leaves_old_file(design, saved, tmp_path, stage):
    target = tmp_path / "design.h5"
    old = dataclasses.replace(design, gamma=123.0)
    save_design(target, old, frf=False)
    old_bytes = target.read_bytes()
    proc = subprocess.Popen([sys.executable, "-c", _KILL_SCRIPT, str(saved), str(target), stage],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("READY"), line + proc.stderr.read()
        tmp = line.split(maxsplit=1)[1].strip()
        assert os.path.exists(tmp) and os.path.dirname(tmp) == str(tmp_path)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    assert target.read_bytes() == old_bytes
    assert load_design(target).gamma == 123.0
    # the only other file is the writer's hidden temporary, never the target
    leftovers = sorted(set(os.listdir(tmp_path)) - {"design.h5"})
    assert leftovers == [os.path.basename(tmp)]
    assert leftovers[0].startswith(".design.h5.") and leftovers[0].endswith(".tmp")
    if stage == "partial":
        with pytest.raises(ArchiveError):
            load_design(tmp)


# ----------------------------------------------------------------------------- bad files


def test_missing_file(tmp_path):
    with pytest.raises(ArchiveError, match="no such file") as exc:
        load_design(tmp_path / "absent.h5")
    assert isinstance(exc.value, OSError)


@pytest.mark.parametrize("keep", [0, 4, 0.5, 0.95])
def test_truncated_file(saved, tmp_path, keep):
    data = saved.read_bytes()
    n = keep if isinstance(keep, int) else int(len(data) * keep)
    p = tmp_path / "t.h5"
    p.write_bytes(data[:n])
    with pytest.raises(ArchiveError, match="truncated"):
        load_design(p)


def test_flipped_data_bytes_are_detected(saved, tmp_path):
    p = tmp_path / "c.h5"
    p.write_bytes(saved.read_bytes())
    with h5py.File(p, "r") as f:
        offset = f["design/controller/A"].id.get_offset()
        nbytes = f["design/controller/A"].id.get_storage_size()
    assert offset is not None and nbytes > 0
    data = bytearray(p.read_bytes())
    data[offset + nbytes // 2] ^= 0x10
    p.write_bytes(bytes(data))
    with pytest.raises(ArchiveError, match="corrupted.*checksum"):
        load_design(p)


def test_edited_value_is_detected(saved, tmp_path):
    p = tmp_path / "e.h5"
    p.write_bytes(saved.read_bytes())
    with h5py.File(p, "r+") as f:
        f["design/gamma"][()] = 0.5
    with pytest.raises(ArchiveError, match="corrupted.*checksum"):
        load_design(p)


def test_garbage_in_the_middle(saved, tmp_path):
    data = bytearray(saved.read_bytes())
    rng = np.random.default_rng(7)
    start = len(data) // 3
    data[start:start + 4096] = rng.integers(0, 256, 4096, dtype=np.uint8).tobytes()
    p = tmp_path / "g.h5"
    p.write_bytes(bytes(data))
    with pytest.raises(ArchiveError, match="corrupted"):
        load_design(p)


def test_foreign_hdf5_file(tmp_path):
    p = tmp_path / "other.h5"
    with h5py.File(p, "w") as f:
        f["x"] = np.arange(3)
        f.attrs["format"] = "somebody-else"
    with pytest.raises(ArchiveError, match="foreign HDF5 file"):
        load_design(p)


def test_foreign_non_hdf5_file(tmp_path):
    p = tmp_path / "notes.h5"
    p.write_text("gamma = 1.0\n" * 20)
    with pytest.raises(ArchiveError, match="not an HDF5 file"):
        load_design(p)


def test_newer_schema(saved, tmp_path):
    p = tmp_path / "n.h5"
    p.write_bytes(saved.read_bytes())
    with h5py.File(p, "r+") as f:
        f.attrs["schema_version"] = np.int64(SCHEMA_VERSION + 1)
    with pytest.raises(ArchiveError, match=f"newer schema.*version {SCHEMA_VERSION + 1}"):
        load_design(p)


def test_class_outside_allow_list_is_refused(saved, tmp_path):
    """A file naming an arbitrary class (e.g. os:system) is never imported or called."""
    p = tmp_path / "evil.h5"
    p.write_bytes(saved.read_bytes())
    with h5py.File(p, "r+") as f:
        f["design/plant/actuator"].attrs["class"] = "os:system"
        f.attrs["sha256"] = h5codec.digest(f)
    with pytest.raises(ArchiveError, match="not in the archive allow-list"):
        load_design(p)


def test_directory_is_not_a_design(tmp_path):
    with pytest.raises(ArchiveError, match="directory"):
        load_design(tmp_path)


def test_schema1_file_is_read_with_renamed_fields():
    """A file written by hinf_casadi 0.1.0 (schema 1, tests/data) loads with today's names."""
    a = load_archive(Path(__file__).parent / "data" / "schema1_controller2.h5")
    assert a.schema_version == 1
    d = a.design
    # the stored numbers are the ones 0.1.0 computed for the paper's Controller 2
    assert d.gamma == pytest.approx(13926.879819303309, rel=1e-12)
    assert d.gamma_claimed == pytest.approx(13927.059803611408, rel=1e-12)
    rep = a.robustness
    assert isinstance(rep, hc.RobustnessReport)
    assert rep.critical_frequency_hz == pytest.approx(28.404706364487943, rel=1e-12)
    assert rep.worst_frequency_hz == pytest.approx(145.42077693823313, rel=1e-12)
    assert isinstance(a.frf, PaperFRF)
    # and the stored controller still certifies the same gamma on the stored plant
    assert hc.certify(d.plant, d.controller).gamma == pytest.approx(d.gamma, rel=1e-6)
    with pytest.deprecated_call():
        assert d.gamma_bound == d.gamma_claimed
