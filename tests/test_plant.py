import numpy as np

from fuzzysmc.modeling import linearize, numeric_jacobian, sdc_model
from fuzzysmc.plants import CartPendulum


def test_sdc_reproduces_rhs():
    p = CartPendulum()
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = rng.uniform(-1.2, 1.2, 4)
        u = rng.normal(size=1)
        A, B = p.sdc(x)
        assert np.allclose(A @ x + B @ u, p.f(0, x, u, [0.0]), atol=1e-12)


def test_analytic_jacobian_matches_numeric():
    p = CartPendulum()
    rng = np.random.default_rng(4)
    for _ in range(5):
        x, u = rng.uniform(-1, 1, 4), rng.normal(size=1)
        Aa, Ba = linearize(p, x, u, method="analytic")
        Ac, Bc = numeric_jacobian(p, x, u, method="complex-step")
        Ad, Bd = numeric_jacobian(p, x, u, method="central")
        assert np.allclose(Aa, Ac, atol=1e-10) and np.allclose(Ba, Bc, atol=1e-10)
        assert np.allclose(Aa, Ad, atol=1e-5) and np.allclose(Ba, Bd, atol=1e-5)


def test_jacobian_at_origin_is_sdc_at_origin():
    p = CartPendulum()
    Aj, Bj = linearize(p, np.zeros(4))
    As, Bs = sdc_model(p, np.zeros(4))
    assert np.allclose(Aj, As, atol=1e-12) and np.allclose(Bj, Bs, atol=1e-12)


def test_builtin_plant_equals_independent_reference():
    # the equations written once (plants/_cart_pendulum.py) against a hand-written NumPy form
    from reference_plants import cart_pendulum_f

    p = CartPendulum()
    rng = np.random.default_rng(5)
    for _ in range(20):
        x, u, d = rng.uniform(-2, 2, 4), rng.normal(size=1), rng.normal(size=1)
        assert np.allclose(p.f(0.0, x, u, d), cart_pendulum_f(x, u[0] + d[0]), rtol=1e-13,
                           atol=1e-12)


def test_builtin_plant_c_equals_numpy():
    # the plant's C (printed from the same equations), compiled, against its NumPy form
    from fuzzysmc.sim._cbuild import cffi_for, load_library

    p = CartPendulum()
    cdef = "void eval(const double *x, const double *u, const double *d, const double *p, double *out);"
    src = ("#include <math.h>\n#define FZ_INLINE inline\n" + p.c_source()
           + "void eval(const double *x, const double *u, const double *d, const double *p, "
             "double *out) { fz_plant(0.0, x, u, d, p, out); }\n")
    lib = load_library(src, what="plant test", cdef=cdef)
    f = cffi_for(cdef)
    rng = np.random.default_rng(6)
    pv = p.param_vector()
    for _ in range(20):
        x, u, d = rng.uniform(-2, 2, 4), rng.normal(size=1), rng.normal(size=1)
        out = np.zeros(4)
        lib.eval(*(f.from_buffer("double[]", np.ascontiguousarray(a)) for a in (x, u, d, pv)),
                 f.from_buffer("double[]", out))
        assert np.allclose(out, p.f(0.0, x, u, d), rtol=1e-14, atol=1e-13)


def test_disturbance_acts_with_input():
    p = CartPendulum()
    x = np.array([0.3, 0.1, 0.0, 0.2])
    assert np.allclose(p.f(0, x, [1.0], [0.5]), p.f(0, x, [1.5], [0.0]))
