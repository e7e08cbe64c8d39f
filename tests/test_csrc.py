"""The fixed C of fuzzysmc/csrc compiled and tested on its own, and the typed descriptions the
generated units are built from (issue «architecture», item 1).

Reference values come from NumPy (numpy.linalg.solve, numpy.linalg.norm) and from the Python
form of the same Butcher tableau (fuzzysmc.sim._integrators), never from the code under test.
"""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from fuzzysmc._ccode import CField, CStruct, CType, fixed_c, real_literal
from fuzzysmc.sim._cbuild import cffi_for, find_compiler, load_library
from fuzzysmc.sim._cgen import (
    DATA_ACCESS,
    FZ_IN,
    FZ_OUT,
    LoopSpec,
    cdef,
    render,
    sizes_c,
    switch_c,
)
from fuzzysmc.sim._integrators import INTEGRATORS, get_integrator, tableau_c
from fuzzysmc.sim._status import Status, status_defines

pytestmark = pytest.mark.skipif(find_compiler() is None, reason="needs a C compiler")

_LINALG_CDEF = """
int t_lu_solve(double *M, double *b);
double t_norm(const double *M);
void t_grade_rates(const double *Z, const double *x, const double *dh, double *hd);
"""


def _linalg_lib(nu: int, nx: int = 3, nr: int = 2, np_: int = 2):
    src = "\n".join([
        fixed_c("fz_base.h"), sizes_c(nx, nu, nr, np_), fixed_c("fz_linalg.h"),
        fixed_c("fz_rates.h"),
        "int t_lu_solve(double *M, double *b) { int piv[FZ_NU]; int ok = fz_lu(M, piv);"
        " if (ok) fz_solve(M, piv, b); return ok; }",
        "double t_norm(const double *M) { return fz_norm(M); }",
        "void t_grade_rates(const double *Z, const double *x, const double *dh, double *hd)"
        " { fz_grade_rates(Z, x, dh, hd); }",
    ])
    return cffi_for(_LINALG_CDEF), load_library(src, what="fz_linalg test", cdef=_LINALG_CDEF)


def _p(f, a):
    return f.cast("double *", f.from_buffer(a))


@pytest.mark.parametrize("nu", [1, 2, 3, 5])
def test_fz_lu_solves_like_numpy(nu):
    f, lib = _linalg_lib(nu)
    rng = np.random.default_rng(nu)
    for _ in range(20):
        M = rng.normal(size=(nu, nu))
        b = rng.normal(size=nu)
        Mc, bc = M.copy(), b.copy()
        assert lib.t_lu_solve(_p(f, Mc), _p(f, bc)) == 1
        np.testing.assert_allclose(bc, np.linalg.solve(M, b), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("nu", [1, 2, 3])
def test_fz_lu_reports_a_singular_matrix(nu):
    f, lib = _linalg_lib(nu)
    M = np.ones((nu, nu)) if nu > 1 else np.zeros((1, 1))
    assert lib.t_lu_solve(_p(f, M.copy()), _p(f, np.ones(nu))) == 0


@pytest.mark.parametrize("nu", [1, 2, 3])
def test_fz_norm_is_the_documented_norm(nu):
    """|M| for 1 x 1, the spectral norm for 2 x 2 (closed form), Frobenius above."""
    f, lib = _linalg_lib(nu)
    rng = np.random.default_rng(10 + nu)
    for _ in range(20):
        M = rng.normal(size=(nu, nu))
        expected = np.linalg.norm(M, 2 if nu <= 2 else "fro")
        assert lib.t_norm(_p(f, M.copy())) == pytest.approx(expected, rel=1e-12)


def test_fz_grade_rates_is_the_chain_rule():
    f, lib = _linalg_lib(1, nx=3, nr=2, np_=2)
    rng = np.random.default_rng(3)
    Z, x, dh = rng.normal(size=(2, 3)), rng.normal(size=3), rng.normal(size=(2, 2))
    hd = np.zeros(2)
    lib.t_grade_rates(_p(f, Z), _p(f, x), _p(f, dh), _p(f, hd))
    np.testing.assert_allclose(hd, dh @ (Z @ x), rtol=1e-13)


_RK_CDEF = "void t_step(double *y, double t, double dt, double lam, int steps);"


@pytest.mark.parametrize("name", sorted(INTEGRATORS))
def test_the_emitted_tableau_steps_like_its_python_form(name):
    """y' = lam y + sin(t): the C stages emitted from the tableau and the tableau's Python
    stage/update agree to round-off, and the global error falls with the method's order."""
    tab = get_integrator(name)
    src = "\n".join([fixed_c("fz_base.h"), tableau_c(tab), """
void t_step(double *y, double t, double dt, double lam, int steps)
{
    double k[FZ_RK_STAGES * 2], ys[2];
    for (int n = 0; n < steps; n++, t += dt) {
        for (int s = 0; s < FZ_RK_STAGES; s++) {
            fz_rk_stage(s, y, k, 2, dt, ys);
            const double ts = t + fz_rk_c[s] * dt;
            k[s * 2] = lam * ys[0] + sin(ts);
            k[s * 2 + 1] = -ys[1];
        }
        fz_rk_update(y, k, 2, dt);
    }
}
"""])
    f = cffi_for(_RK_CDEF)
    lib = load_library(src, what="tableau test", cdef=_RK_CDEF)

    def python(y, dt, steps, lam):
        t = 0.0
        for _ in range(steps):
            k = []
            for s in range(tab.stages):
                ys = tab.stage_state(s, y, k, dt)
                k.append(np.array([lam * ys[0] + np.sin(t + tab.c[s] * dt), -ys[1]]))
            y = tab.update(y, k, dt)
            t += dt
        return y

    lam = -2.0
    errors = []
    for steps in (20, 40):
        y = np.array([1.0, 1.0])
        lib.t_step(_p(f, y), 0.0, 1.0 / steps, lam, steps)
        np.testing.assert_allclose(y, python(np.array([1.0, 1.0]), 1.0 / steps, steps, lam),
                                   rtol=1e-13)
        errors.append(abs(y[1] - np.exp(-1.0)))
    assert errors[0] / errors[1] == pytest.approx(2.0 ** tab.order, rel=0.15)


def test_a_tableau_that_is_not_explicit_is_refused():
    from fuzzysmc.sim._integrators import ButcherTableau

    with pytest.raises(ValueError, match="explicit"):
        ButcherTableau("implicit", (0.0, 1.0), ((0.0, 0.5), (0.5, 0.5)), (0.5, 0.5), 2, "x")
    with pytest.raises(Exception, match="rk4"):
        get_integrator("rk45")


@pytest.mark.parametrize("precision", ["double", "float"])
def test_every_fixed_file_compiles_warning_free_in_both_precisions(tmp_path, precision):
    """The fixed files with a generated header of sizes, struct and stubs, in C99 with
    -Wall -Wextra -pedantic -Werror (and -Wdouble-promotion -Wfloat-conversion for float):
    fz_law.h in each C'x mode (with fz_linalg.h, and fz_rates.h for a C'x term),
    fz_feedback.h, fz_disturbance.h, fz_loop.c, fz_stepper.c."""
    cc = find_compiler()[0]
    extra = ["-Wdouble-promotion", "-Wfloat-conversion"] if precision == "float" else []
    grades = ("static inline int fz_grades(const fz_real *x, const fz_real *p, fz_real *h,"
              " fz_real *dh) { (void)p; h[0] = FZ_R(0.5) + FZ_R(0.0) * x[0]; h[1] = FZ_R(0.5);"
              " dh[0] = FZ_R(0.0); dh[1] = FZ_R(0.0); return 1; }")
    plant = ("static FZ_INLINE void fz_plant(fz_real t, const fz_real *x, const fz_real *u,"
             " const fz_real *d, const fz_real *p, fz_real *out) { (void)t; (void)p;"
             " out[0] = x[1]; out[1] = u[0] + d[0]; }")
    for controller, cdot in (("smc", "none"), ("smc", "exact"), ("smc", "robust"),
                             ("feedback", "none")):
        if controller == "feedback":
            law = [fixed_c("fz_feedback.h")]
        else:
            law = [switch_c("sat"), fixed_c("fz_linalg.h"),
                   fixed_c("fz_rates.h") if cdot != "none" else "",
                   f"#define FZ_CDOT FZ_CDOT_{cdot.upper()}", fixed_c("fz_law.h")]
        parts = ["#define FZ_SINGLE" if precision == "float" else "", fixed_c("fz_base.h"),
                 sizes_c(2, 1, 2, 1), status_defines(), FZ_IN.typedef(), FZ_OUT.typedef(),
                 DATA_ACCESS, grades, *law, plant,
                 fixed_c("fz_disturbance.h"), tableau_c(get_integrator("rk4")),
                 fixed_c("fz_loop.c"), fixed_c("fz_stepper.c")]
        src = tmp_path / f"{controller}_{cdot}.c"
        src.write_text("\n".join(parts))
        proc = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-pedantic-errors", "-Werror",
                               "-Wno-unused-function", *extra, "-c", "-o", str(src) + ".o",
                               str(src)], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr


def test_a_struct_field_left_unset_is_refused():
    """The check the typed description exists for: a slot never written (the plant FMU's
    der(x) read 0) cannot happen in a struct filled from Python."""
    s = CStruct("t_in", (CField("a", CType.REAL, "a"), CField("v", CType.REALS, "v")))
    f = cffi_for("typedef double fz_real;\n" + s.typedef())
    with pytest.raises(KeyError, match="fields not set: v"):
        s.fill(f, {"a": 1.0})
    with pytest.raises(KeyError, match="not fields: b"):
        s.fill(f, {"a": 1.0, "v": np.zeros(2), "b": 2})
    filled = s.fill(f, {"a": 2.5, "v": np.arange(3.0)})
    assert filled.cdata.a == 2.5 and filled.cdata.v[2] == 2.0
    with pytest.raises(KeyError, match="fields not set: a"):
        s.initializer({"v": "V"})
    assert s.initializer({"a": "FZ_R(1.0)", "v": "V"}) == "{FZ_R(1.0), V}"


def test_the_engine_fills_every_field_of_its_structs(paper_config, corrected_design):
    """A run sets every fz_in / fz_out field by name (the fill refuses otherwise): a run
    that completes shows that the engine's value table covers the typed description."""
    from dataclasses import replace

    from fuzzysmc.sim import simulate, smc_controller

    spec = smc_controller(paper_config.model, corrected_design, paper_config.controller)
    res = simulate(paper_config.plant, spec, replace(paper_config.simulation, horizon=0.01))
    assert res.success and len(FZ_IN.names) == len(set(FZ_IN.names))


def test_the_engine_unit_is_its_description():
    """The cffi declaration and the C typedef of the engine's structs are one text, and the
    statuses in the C are the enum's."""
    spec = LoopSpec(n=2, m=1, r=2, p=1, controller="smc", cdot="none", switching="sign",
                    grades="", plant="")
    src = render(spec)
    assert FZ_IN.typedef() in src and FZ_OUT.typedef() in src
    assert FZ_IN.typedef() in cdef(FZ_IN, functions="")
    for s in Status:
        assert f"#define FZ_{s.name} {int(s)}" in src
    assert [int(s) for s in Status] == list(range(len(Status)))


def test_real_literals():
    assert real_literal(0.5) == "FZ_R(0.5)" and real_literal(2) == "FZ_R(2.0)"
    assert real_literal(1e-14) == "FZ_R(1e-14)" and "HUGE_VAL" in real_literal(float("inf"))
    with pytest.raises(ValueError):
        real_literal(float("nan"))
    assert float(real_literal(1 / 3)[5:-1]) == 1 / 3  # 17 significant digits: exact


def test_only_the_engine_divides_by_an_unguarded_divisor():
    """FZ_DIVISOR keeps an exported controller from ever dividing by zero (the FPU-trap case);
    the engine, in the host's default floating-point environment, divides by the divisor
    itself (the results where the guard fails are discarded either way)."""
    from fuzzysmc.sim._cgen import law_unit

    spec = LoopSpec(n=2, m=1, r=2, p=1, controller="smc", cdot="none", switching="sign",
                    grades="", plant="")
    assert render(spec).startswith("#define FZ_UNGUARDED_DIVISORS")
    assert "FZ_UNGUARDED_DIVISORS" not in law_unit(spec)  # the export's part of the C
    base = fixed_c("fz_base.h")
    assert "#define FZ_DIVISOR(ok, d) ((ok) ? (d) : FZ_R(1.0))" in base


def test_a_run_that_stops_says_what_to_try():
    """Each failure code carries what to try into the run's message (Status.remedy)."""
    for s in Status:
        text = s.message(t=1.5, steps=10, horizon=1.0, bound=1e3)
        assert (("; try " + s.remedy) in text) == (s is not Status.OK) and s.meaning
