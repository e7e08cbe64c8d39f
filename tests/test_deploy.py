"""Exported controllers (C99, FMI 2.0 co-simulation) and plants (FMI 2.0 model exchange),
verified in closed loop against the engine (issue «deploy»)."""

import subprocess
import zipfile
from dataclasses import replace

import numpy as np
import pytest

from conftest import PAPER_TOML, ROOT
from fuzzysmc import design_surface, load_config, simulate, smc_controller
from fuzzysmc.cli import main
from fuzzysmc.deploy import PlantStepper, controller_c, load_controller
from fuzzysmc.errors import InputError
from fuzzysmc.sim._cbuild import find_compiler

MAGLEV = ROOT / "examples" / "maglev.toml"
PERIOD = 1e-3  # the controller's period: 10 integration steps of the engine (1e-4 s)


def _setup(path):
    cfg = load_config(path)
    res = design_surface(cfg.model, cfg.design)
    assert res.certified
    spec = smc_controller(cfg.model, res, replace(cfg.controller, sample_period=PERIOD))
    return cfg, spec


def _c_loop(cfg, spec, precision="double"):
    """The exported controller (compiled by the system compiler) with the engine's plant."""
    c = controller_c(spec, period=PERIOD, prefix="ctl", precision=precision)
    ffi, lib = load_controller(c)
    state = ffi.new("ctl_state *")
    lib.ctl_init(state)
    stepper = PlantStepper(cfg.plant, cfg.disturbance, cfg.model.r)
    sim = cfg.simulation
    n, m, hold = cfg.model.n, cfg.model.m, int(round(PERIOD / sim.step))
    xb, ub = ffi.new(f"{precision}[{n}]"), ffi.new(f"{precision}[{m}]")
    x, u = np.array(sim.x0, dtype=float), np.zeros(m)
    xs, us, Ss = [], [], []
    for k in range(sim.n_steps + 1):
        if k % hold == 0:
            for a in range(n):
                xb[a] = x[a]
            assert lib.ctl_step(state, xb, ub) == 0
            u = np.array([ub[a] for a in range(m)])
            Ss.append([state.S[a] for a in range(m)])
        xs.append(x.copy())
        us.append(u.copy())
        if k < sim.n_steps:
            stepper.step(k * sim.step, sim.step, x, u)
    return np.array(xs), np.array(us), np.array(Ss)


@pytest.mark.parametrize("path", [PAPER_TOML, MAGLEV], ids=["paper", "maglev"])
def test_exported_c_reproduces_the_engine_sample_by_sample(path):
    """Over the whole scenario (paper: 10 s): the same switching decision at every sample and
    the same trajectory. Both compute the law with the same C and flags, so the agreement is
    to the last bit (asserted to 1e-9, the issue's bound)."""
    cfg, spec = _setup(path)
    engine = simulate(cfg.plant, spec, replace(cfg.simulation, record_every=1), cfg.disturbance)
    assert engine.status == "completed"
    x, u, S = _c_loop(cfg, spec)
    hold = int(round(PERIOD / cfg.simulation.step))
    assert np.array_equal(np.sign(S), np.sign(engine.S[::hold]))
    assert np.max(np.abs(x - engine.x)) <= 1e-9
    assert np.max(np.abs(u - engine.u)) <= 1e-9


def test_a_float_build_runs_and_its_error_is_measured(capsys):
    cfg, spec = _setup(PAPER_TOML)
    engine = simulate(cfg.plant, spec, replace(cfg.simulation, record_every=1), cfg.disturbance)
    x, u, _ = _c_loop(cfg, spec, precision="float")
    err = float(np.max(np.abs(x - engine.x)))
    with capsys.disabled():
        print(f"\nfloat build: max |x_float - x_double| = {err:.3g} over "
              f"{cfg.simulation.horizon:g} s, ||x(end)|| = {np.linalg.norm(x[-1]):.3g}")
    # single precision (eps 6e-8) in a chattering loop: still converges, close to the double
    assert np.linalg.norm(x[-1]) < 1e-2 and 0 < err < 1e-1


def test_the_exported_files_are_warning_free_c99(tmp_path):
    cc, _ = find_compiler()
    for precision in ("double", "float"):
        out = tmp_path / precision
        assert main(["export", str(PAPER_TOML), "--target", "c", "--out", str(out), "--period",
                     "1e-3", "--name", "pctl", "--precision", precision]) == 0
        header = (out / "pctl.h").read_text()
        assert "verdict CERTIFIED" in header and "certificate:" in header
        driver = out / "main.c"
        driver.write_text('#include "pctl.h"\nint main(void) { pctl_state s; pctl_init(&s); '
                          'pctl_real x[4] = {1.0, 0.0, 0.5, 0.0}, u[1]; '
                          'return pctl_step(&s, x, u); }\n')
            # float: no expression promoted to double (an FPU without double precision)
        extra = ["-Wdouble-promotion"] if precision == "float" else []
        proc = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic-errors",
                               "-O2", *extra, "-o", str(out / "a.out"), str(out / "pctl.c"),
                               str(driver), "-lm"], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        assert subprocess.run([str(out / "a.out")]).returncode == 0
        assert "malloc" not in (out / "pctl.c").read_text()


@pytest.mark.slow
@pytest.mark.parametrize("path", [PAPER_TOML, MAGLEV], ids=["paper", "maglev"])
def test_fmus_validate_and_reproduce_the_engine_under_fmpy(path, tmp_path):
    from fmpy.validation import validate_fmu

    from fuzzysmc.deploy import fmu_closed_loop

    cfg, spec = _setup(path)
    period = ["--period", repr(PERIOD)]
    assert main(["export", str(path), "--target", "fmu", "--out", str(tmp_path / "c"),
                 "--name", "ctl", *period]) == 0
    assert main(["export", str(path), "--target", "plant-fmu", "--out", str(tmp_path / "p"),
                 "--name", "plant"]) == 0
    ctl, plant = tmp_path / "c" / "ctl.fmu", tmp_path / "p" / "plant.fmu"
    assert validate_fmu(str(ctl)) == [] and validate_fmu(str(plant)) == []
    names = zipfile.ZipFile(ctl).namelist()
    assert "modelDescription.xml" in names and "binaries/linux64/ctl.so" in names
    loop = fmu_closed_loop(ctl, plant, period=PERIOD, step=cfg.simulation.step,
                           horizon=cfg.simulation.horizon, disturbance=cfg.disturbance)
    engine = simulate(cfg.plant, spec, replace(cfg.simulation, record_every=1), cfg.disturbance)
    # the plant FMU computes with the engine's C and the master with the engine's RK4 stages
    assert np.max(np.abs(loop["x"] - engine.x)) <= 1e-9
    assert np.max(np.abs(loop["u"] - engine.u)) <= 1e-9
    # bad arguments of the FMPy loop are input errors, not tracebacks from inside FMPy
    kw = {"period": PERIOD, "step": cfg.simulation.step, "horizon": 0.01}
    for args, kwargs, match in (((plant, ctl), kw, "co-simulation"),
                                ((ctl, plant), {**kw, "step": 3e-4}, "whole number"),
                                ((ctl, plant), {**kw, "step": 0.0}, "finite value > 0"),
                                ((ctl, plant), {**kw, "horizon": -1.0}, "finite value >= 0")):
        with pytest.raises(InputError, match=match):
            fmu_closed_loop(*args, **kwargs)
    assert loop["status"] == "completed" and loop["log"] == []


@pytest.mark.slow
def test_an_fmu_loop_whose_controller_discards_a_step_fails_cleanly(tmp_path):
    """The controller FMU returns fmi2Discard where the law is undefined (here G = 0): the loop
    reports "failed" with the time, the FMU's message is collected (never printed)."""
    from fuzzysmc.deploy import controller_fmu, fmu_closed_loop, plant_fmu

    cfg, spec = _setup(PAPER_TOML)
    c = controller_c(replace(spec, G=np.zeros_like(spec.G)), period=PERIOD, prefix="bad")
    (tmp_path / "c.fmu").write_bytes(controller_fmu(c, state_names=cfg.model.state_names,
                                                    input_names=("F",)))
    (tmp_path / "p.fmu").write_bytes(plant_fmu(cfg.plant, model_id="p", x0=cfg.simulation.x0))
    loop = fmu_closed_loop(tmp_path / "c.fmu", tmp_path / "p.fmu", period=PERIOD,
                           step=cfg.simulation.step, horizon=0.01)
    assert loop["status"] == "failed" and "t = 0 s" in loop["message"]
    assert loop["x"].shape == (0, 4)
    assert any("discarded" in msg for _, _, msg in loop["log"])


def test_export_needs_a_period_and_refuses_uncertified_designs(tmp_path, capsys):
    assert main(["export", str(PAPER_TOML), "--target", "c", "--out", str(tmp_path / "a")]) == 2
    err = capsys.readouterr().err
    assert "controller.sample_period" in err and len(err.strip().splitlines()) == 1
    bad = tmp_path / "bad.toml"
    bad.write_text(PAPER_TOML.read_text().replace('method = "corrected"', 'method = "paper"'))
    assert main(["export", str(bad), "--target", "c", "--out", str(tmp_path / "b"), "--period",
                 "1e-3"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("fuzzysmc: refused: the design is infeasible") and "--allow-uncertified" in err
    assert not (tmp_path / "b").exists()  # nothing written


def test_export_without_a_compiler_exits_2(tmp_path, capsys, monkeypatch):
    import fuzzysmc.deploy._fmu as fmu

    monkeypatch.setattr(fmu, "find_compiler", lambda: None)
    assert main(["export", str(PAPER_TOML), "--target", "plant-fmu", "--out",
                 str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err.strip()
    assert "no C compiler" in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("target", ["c", "plant-fmu"])
@pytest.mark.parametrize("name", ["my-ctl", "1abc", "../escape", "", "fz", "FZ_x", "fmu"])
def test_a_name_that_is_not_a_c_identifier_exits_2_and_writes_nothing(tmp_path, capsys,
                                                                       target, name):
    out = tmp_path / "out"
    assert main(["export", str(PAPER_TOML), "--target", target, "--out", str(out), "--period",
                 "1e-3", "--name", name]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("fuzzysmc: error: --name: ") and len(err.splitlines()) == 1
    assert "C identifier" in err or "generated code's own" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("period", ["0", "-1", "nan", "inf"])
def test_a_period_that_is_not_finite_and_positive_exits_2(tmp_path, capsys, period):
    out = tmp_path / "out"
    assert main(["export", str(PAPER_TOML), "--target", "c", "--out", str(out),
                 f"--period={period}"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--period" in err and len(err.splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize("precision", ["double", "float"])
def test_a_non_finite_state_is_reported_and_leaves_the_controller_untouched(precision):
    """A sensor fault (x not finite) or a state so large that the law overflows: the step
    returns <PREFIX>_NOT_FINITE (Status.NOT_FINITE), writes no u and keeps the gains; the next
    finite x works."""
    from fuzzysmc.sim._status import Status

    cfg, spec = _setup(PAPER_TOML)
    c = controller_c(spec, period=PERIOD, prefix="nf", precision=precision)
    ffi, lib = load_controller(c)
    state = ffi.new("nf_state *")
    lib.nf_init(state)
    u = ffi.new(f"{precision}[1]")
    u[0] = 12.5
    rho = (state.rho[0], state.rho[1])
    big = 1e200 if precision == "double" else 3e38
    for bad in ([float("inf"), 0, 0, 0], [float("nan"), 0, 0, 0], [big, big, big, big]):
        assert lib.nf_step(state, ffi.new(f"{precision}[4]", bad), u) == Status.NOT_FINITE
        assert u[0] == 12.5 and (state.rho[0], state.rho[1]) == rho
        assert state.status == Status.NOT_FINITE
    assert lib.nf_step(state, ffi.new(f"{precision}[4]", [0.1, 0, 0.05, 0]), u) == 0
    assert np.isfinite(u[0]) and u[0] != 12.5


def test_where_the_law_is_undefined_the_step_writes_nothing():
    """G = 0 makes C(h) B(h) singular everywhere: <PREFIX>_LAW_UNDEFINED, u and S not written,
    the gains kept (a caller that holds the previous u never applies a NaN)."""
    from fuzzysmc.sim._status import Status

    cfg, spec = _setup(PAPER_TOML)
    c = controller_c(replace(spec, G=np.zeros_like(spec.G)), period=PERIOD, prefix="ud")
    assert f"#define UD_LAW_UNDEFINED {int(Status.LAW_UNDEFINED)}" in c.header
    codes = [int(line.split()[2]) for line in c.header.splitlines()
             if line.startswith("#define UD_") and line.split()[1] in
             {f"UD_{s.name}" for s in Status}]
    assert codes == list(range(len(codes))) and codes[0] == Status.OK  # contiguous, 0 = ok
    ffi, lib = load_controller(c)
    state = ffi.new("ud_state *")
    lib.ud_init(state)
    u = ffi.new("double[1]", [12.5])
    rho = (state.rho[0], state.rho[1])
    assert lib.ud_step(state, ffi.new("double[4]", [0.1, 0, 0.05, 0]), u) == Status.LAW_UNDEFINED
    assert u[0] == 12.5 and state.S[0] == 0.0 and (state.rho[0], state.rho[1]) == rho


def test_an_uncertified_export_says_so_in_the_header(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(PAPER_TOML.read_text().replace('method = "corrected"', 'method = "paper"'))
    assert main(["export", str(bad), "--target", "c", "--out", str(tmp_path / "o"), "--period",
                 "1e-3", "--allow-uncertified", "--name", "u"]) == 0
    header = (tmp_path / "o" / "u.h").read_text()
    assert "WARNING: UNCERTIFIED design (verdict infeasible)" in header
    assert "certificate: NONE, the design is infeasible" in header


def test_a_float_period_outside_single_precision_exits_2(tmp_path, capsys):
    for period in ("1e-300", "1e39"):
        assert main(["export", str(PAPER_TOML), "--target", "c", "--out", str(tmp_path / "o"),
                     "--period", period, "--precision", "float"]) == 2
        assert "float precision" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("flags", [["--period", "1e-3"], ["--precision", "float"],
                                   ["--design", "d.json"], ["--allow-uncertified"]])
def test_plant_fmu_refuses_the_controller_flags(tmp_path, capsys, flags):
    assert main(["export", str(PAPER_TOML), "--target", "plant-fmu", "--out",
                 str(tmp_path / "p"), *flags]) == 2
    err = capsys.readouterr().err.strip()
    assert f"{flags[0]}: does not apply to --target plant-fmu" in err
    assert not (tmp_path / "p").exists()


def test_a_refused_forced_export_writes_nothing(tmp_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / "fuzzysmc_ctl.c").write_text("mine\n")  # the user's, not fuzzysmc's
    assert main(["export", str(PAPER_TOML), "--target", "c", "--out", str(out), "--force",
                 "--period", "1e-3"]) == 2
    assert "would replace fuzzysmc_ctl.c" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["fuzzysmc_ctl.c"]
    assert (out / "fuzzysmc_ctl.c").read_text() == "mine\n"


def test_every_plant_fmu_variable_reads_its_value(tmp_path):
    """der(x) read through fmi2GetReal equals fmi2GetDerivatives at the same time, state and
    inputs (it read 0 while only y = x was copied to the outputs), and y = x."""
    pytest.importorskip("fmpy")
    from ctypes import POINTER

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model, fmi2Real

    from fuzzysmc.deploy import plant_fmu

    cfg = load_config(PAPER_TOML)
    path = tmp_path / "p.fmu"
    path.write_bytes(plant_fmu(cfg.plant, model_id="p", x0=cfg.simulation.x0))
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = cfg.plant.state_names
    fmu = FMU2Model(guid=md.guid, unzipDirectory=extract(str(path)), instanceName="p",
                    modelIdentifier=md.modelExchange.modelIdentifier)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.enterContinuousTimeMode()
    x = np.array([0.3, -0.2, 0.1, 0.4])
    fmu.setContinuousStates(x.ctypes.data_as(POINTER(fmi2Real)), x.size)
    fmu.setReal([vr[cfg.plant.input_names[0]]], [2.5])
    fmu.setTime(0.25)
    der = np.zeros(x.size)
    fmu.getDerivatives(der.ctypes.data_as(POINTER(fmi2Real)), der.size)
    read = np.array(fmu.getReal([vr[f"der({s})"] for s in names]))
    y = np.array(fmu.getReal([vr[f"y_{s}"] for s in names]))
    fmu.terminate()
    fmu.freeInstance()
    assert np.all(der != 0.0) or np.count_nonzero(der) >= 2
    np.testing.assert_array_equal(read, der)
    np.testing.assert_array_equal(y, x)
    f = np.asarray(cfg.plant.f(0.25, x, np.array([2.5]), np.zeros(1)), dtype=float)
    np.testing.assert_allclose(der, f, rtol=1e-12, atol=1e-14)  # the plant's own equations
