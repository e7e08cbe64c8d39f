import numpy as np
import pytest

from fuzzysmc.fuzzy import (
    Complement,
    DSigmoid,
    Gaussian,
    Linear,
    PSigmoid,
    Sigmoid,
    Trapezoidal,
    Triangular,
)

MFS = [
    Sigmoid(2.0, 0.3),
    PSigmoid(7, -np.pi / 24, -7, np.pi / 24),
    DSigmoid(5, -1, 5, 1),
    Gaussian(0.7, 0.2),
    Triangular(-1, 0.2, 1.5),
    Trapezoidal(-2, -1, 0.5, 2),
    Linear(-1, 2),
    Complement(PSigmoid(7, -np.pi / 24, -7, np.pi / 24)),
]


@pytest.mark.parametrize("mf", MFS, ids=lambda m: type(m).__name__)
def test_derivative_matches_central_differences(mf):
    # avoid the kinks of the piecewise-linear ones
    z = np.linspace(-2.9, 2.9, 997) + 1e-3
    h = 1e-6
    fd = (mf.value(z + h) - mf.value(z - h)) / (2 * h)
    assert np.max(np.abs(fd - mf.derivative(z))) < 1e-6


@pytest.mark.parametrize("mf", MFS, ids=lambda m: type(m).__name__)
def test_values_in_unit_interval(mf):
    v = mf.value(np.linspace(-50, 50, 2001))
    assert np.all(v >= 0) and np.all(v <= 1)


def test_paper_m1_formula():
    # M1 of the paper, Section 4, written out literally.
    z = np.linspace(-np.pi, np.pi, 501)
    literal = (1 - 1 / (1 + np.exp(-7 * (z - np.pi / 24)))) / (1 + np.exp(-7 * (z + np.pi / 24)))
    mf = PSigmoid(7, -np.pi / 24, -7, np.pi / 24)
    assert np.max(np.abs(mf.value(z) - literal)) < 1e-15
    assert np.allclose(Complement(mf).value(z), 1 - literal, atol=1e-15)


EXAMPLES = {"sigmf": (2.0, 0.3), "psigmf": (7, -np.pi / 24, -7, np.pi / 24),
            "dsigmf": (5, -1, 5, 1), "gaussmf": (0.7, 0.2), "trimf": (-1, 0.2, 1.5),
            "trapmf": (-2, -1, 0.5, 2), "linear": (-1, 2)}


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_c_form_of_every_kind_equals_numpy(name):
    # each registry entry's C form (grade and derivative), compiled, against its NumPy form
    from fuzzysmc._ccode import fixed_c
    from fuzzysmc.fuzzy._membership import MEMBERSHIP_KINDS, make_membership, sigmoid_c
    from fuzzysmc.sim._cbuild import cffi_for, load_library

    assert set(EXAMPLES) == set(MEMBERSHIP_KINDS)  # a new kind needs an example here
    cdef = "void eval(const double *p, const double *z, double *g, double *dg, long count);"
    src = (fixed_c("fz_base.h") + sigmoid_c() + "void eval(const double *p, const double *zv, "
           "double *gv, double *dgv, long count) { for (long k = 0; k < count; k++) { "
           "double z = zv[k], g, dg; " + MEMBERSHIP_KINDS[name].c_code + " gv[k] = g; dgv[k] = dg; } }\n")
    lib = load_library(src, what=f"{name} test", cdef=cdef)
    f = cffi_for(cdef)
    params = np.zeros(4)
    params[: len(EXAMPLES[name])] = EXAMPLES[name]
    z = np.linspace(-3, 3, 301) + 1e-4
    g, dg = np.zeros_like(z), np.zeros_like(z)
    lib.eval(f.from_buffer("double[]", params), f.from_buffer("double[]", z),
             f.from_buffer("double[]", g), f.from_buffer("double[]", dg), z.size)
    mf = make_membership(name, EXAMPLES[name])
    assert np.allclose(g, mf.value(z), atol=1e-14, rtol=0)
    assert np.allclose(dg, mf.derivative(z), atol=1e-12, rtol=0)


def test_invalid_parameters_rejected():
    with pytest.raises(ValueError, match="trimf"):
        Triangular(1, 0, 2)
    with pytest.raises(ValueError, match="sigma"):
        Gaussian(0.0, 1.0)
