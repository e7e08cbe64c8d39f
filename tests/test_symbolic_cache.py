"""The cache of derived symbolic products (issue «architecture», item 7): a warm load imports no
sympy, gives the same bits as a cold one, and nothing loaded from the cache is trusted."""

import hashlib
import inspect
import json
import os
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from conftest import PAPER_TOML, ROOT
from fuzzysmc import _symcache as _cache
from fuzzysmc.config import load_config
from fuzzysmc.plants._equations import _SYMBOLIC, EquationPlant
from fuzzysmc.sim import feedback_controller, simulate, smc_controller
from fuzzysmc.sim._options import SimulationOptions

SECTOR_TOML = ROOT / "examples" / "cart_pendulum_sector.toml"
RNG = np.random.default_rng(7)
POINTS = RNG.normal(scale=0.4, size=(16, 4))


@pytest.fixture(scope="module")
def template(tmp_path_factory):
    """A cache filled by cold loads of the paper's and the sector example, and their
    products."""
    root = tmp_path_factory.mktemp("template")
    saved = dict(_SYMBOLIC)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FUZZYSMC_CACHE", str(root))
        mp.delenv(_cache.SWITCH, raising=False)
        _SYMBOLIC.clear()
        products = {path: _products(load_config(path)) for path in (PAPER_TOML, SECTOR_TOML)}
    _SYMBOLIC.clear()
    _SYMBOLIC.update(saved)
    return root / "symbolic", products


@pytest.fixture
def warm(fresh, template):
    """``fresh`` holding a copy of the template's entries; returns the cold products."""
    shutil.copytree(template[0], fresh)
    fresh.chmod(0o700)
    return template[1]


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    """An empty FUZZYSMC_CACHE and no products in memory (restored afterwards: the other
    tests keep their warm plants)."""
    monkeypatch.setenv("FUZZYSMC_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv(_cache.SWITCH, raising=False)
    saved = dict(_SYMBOLIC)
    _SYMBOLIC.clear()
    yield tmp_path / "cache" / "symbolic"
    _SYMBOLIC.clear()
    _SYMBOLIC.update(saved)


def _forget():
    """A new process, as far as the products are concerned."""
    _SYMBOLIC.clear()


def _products(cfg) -> dict:
    """Every derived product of a config, as arrays (texts as bytes)."""
    plant, model = cfg.plant, cfg.model
    out = {"A": model.A, "B": model.B,
           "c": np.frombuffer(plant.c_source().encode(), dtype=np.uint8)}
    u = np.array([0.3])
    out["f"] = np.array([plant.f(0.1, x, u, u / 3) for x in POINTS])
    out["f_complex"] = np.array([plant.f(0.0, x + 1e-30j, u, 0 * u) for x in POINTS])
    out["jacobian"] = np.array([np.concatenate([M.ravel() for M in plant.jacobian(x, u)])
                                for x in POINTS])
    out["sdc"] = np.array([np.concatenate([M.ravel() for M in plant.sdc(x)]) for x in POINTS])
    if model.premise_map is not None:
        out["premises"] = model.premise_map.evaluate(POINTS)
        out["premise_c"] = np.frombuffer("\n".join(model.premise_map.code).encode(), np.uint8)
        out["sector"] = np.frombuffer(json.dumps(cfg.sector.to_dict(), sort_keys=True).encode(),
                                      np.uint8)
    return out


def _assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k]), k


def _assert_close(a: dict, b: dict) -> None:
    """For a product derived again in this process: sympy prints the same equations in
    another term order after other symbolic work in the same process (the code before the
    cache did too), so the re-derived evaluator may differ in the last bit."""
    assert a.keys() == b.keys()
    for k in a:
        if a[k].dtype == np.uint8:
            assert len(a[k]) == len(b[k]), k  # a text: the same up to the term order
        else:
            assert np.allclose(a[k], b[k], rtol=1e-12, atol=1e-14), k


def _entries(folder: Path, kind: str) -> list[Path]:
    return sorted(folder.glob(f"{kind}-*.json"))


def _rewrite(entry: Path, payload: bytes) -> None:
    """Replace an entry and its recorded SHA-256 (a tampering that the hash cannot see)."""
    entry.write_bytes(payload)
    entry.with_suffix(".sha256").write_text(hashlib.sha256(payload).hexdigest() + "\n")


def _edit(entry: Path, change) -> None:
    doc = json.loads(entry.read_bytes())
    change(doc["data"])
    _rewrite(entry, json.dumps(doc).encode())


# -- same bits, cold and warm -------------------------------------------------------------
@pytest.mark.parametrize("path", [PAPER_TOML, SECTOR_TOML], ids=["paper", "sector"])
def test_cold_and_warm_give_the_same_bits(fresh, path):
    cold = _products(load_config(path))
    assert _entries(fresh, "plant-f") and _entries(fresh, "plant-c")
    _forget()
    _assert_same(cold, _products(load_config(path)))


def test_fresh_processes_without_cold_and_warm_cache_give_the_same_bits(fresh, tmp_path):
    """Each command is a fresh process: without the cache (lambdify's functions, as before
    the cache), with an empty cache and with the cache it filled, every product of the
    paper's and the sector example has the same bits; the warm process imports neither sympy
    nor scipy's optimisers and samplers (the sector model's bounds and check are cached)."""
    script = tmp_path / "dump.py"  # the test module itself would import conftest
    script.write_text(
        "import json, sys\nimport numpy as np\nfrom fuzzysmc.config import load_config\n"
        f"POINTS = np.array({POINTS.tolist()!r})\n\n"
        + inspect.getsource(_products) + "\n\nout = {}\n"
        f"for tag, path in (('paper', {str(PAPER_TOML)!r}), ('sector', {str(SECTOR_TOML)!r})):\n"
        "    out.update({f'{tag}:{k}': v for k, v in _products(load_config(path)).items()})\n"
        "np.savez(sys.argv[1], **out)\n"
        "print(sorted(m for m in ('sympy', 'scipy.stats', 'scipy.optimize') "
        "if m in sys.modules))\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    runs = {}
    for name, switch in (("off", "0"), ("cold", "1"), ("warm", "1")):
        proc = subprocess.run([sys.executable, str(script), str(tmp_path / name)], check=True,
                              env=dict(env, **{_cache.SWITCH: switch}), capture_output=True,
                              text=True)
        with np.load(tmp_path / f"{name}.npz") as z:
            runs[name] = {k: z[k] for k in z.files}
        assert ("sympy" in proc.stdout) == (name != "warm"), (name, proc.stdout, proc.stderr)
    assert proc.stdout.strip() == "[]"
    _assert_same(runs["off"], runs["cold"])
    _assert_same(runs["cold"], runs["warm"])


def test_paper_trajectory_is_the_same_cold_and_warm(fresh, corrected_design):
    runs = []
    for _ in range(2):
        _forget()
        c = load_config(PAPER_TOML)
        spec = smc_controller(c.model, corrected_design, c.controller)
        runs.append(simulate(c.plant, spec, replace(c.simulation, horizon=1.0), c.disturbance))
    assert _entries(fresh, "plant-c")
    a, b = runs
    assert np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u) and a.metrics == b.metrics


def test_sector_trajectory_is_the_same_cold_and_warm(fresh):
    runs = []
    for _ in range(2):
        _forget()
        c = load_config(SECTOR_TOML)
        spec = feedback_controller(c.model, np.full((c.model.m, c.model.n), 0.5))
        sim = SimulationOptions(x0=(0.4, 0.0, 0.1, 0.0), horizon=0.5, step=1e-3)
        runs.append(simulate(c.plant, spec, sim, c.disturbance))
    assert _entries(fresh, "sector")
    assert np.array_equal(runs[0].x, runs[1].x) and np.array_equal(runs[0].u, runs[1].u)


# -- where and how entries are written ----------------------------------------------------
def test_entries_are_private_files_written_atomically(fresh):
    load_config(SECTOR_TOML).plant.c_source()
    assert (fresh.stat().st_mode & 0o777) == 0o700
    files = sorted(fresh.iterdir())
    assert files and not [f for f in files if f.name.startswith(".")]  # no temporary left
    for f in files:
        assert (f.stat().st_mode & 0o777) == 0o600
    for entry in fresh.glob("*.json"):
        recorded = entry.with_suffix(".sha256").read_text().strip()
        assert hashlib.sha256(entry.read_bytes()).hexdigest() == recorded


def test_a_failing_write_only_skips_the_cache(fresh, monkeypatch):
    def refuse(*args, **kwargs):
        raise OSError(28, "No space left on device")

    with monkeypatch.context() as mp:
        mp.setattr(_cache.os, "replace", refuse)
        cold = _products(load_config(PAPER_TOML))
    assert not [f for f in fresh.iterdir()]  # temporaries removed
    _forget()
    _assert_close(cold, _products(load_config(PAPER_TOML)))


def test_a_folder_others_can_write_is_not_used(fresh):
    fresh.mkdir(parents=True)
    fresh.chmod(0o777)
    try:
        load_config(PAPER_TOML).plant.c_source()
        assert not list(fresh.iterdir())
    finally:
        fresh.chmod(0o700)


def test_the_key_covers_the_equations_and_the_versions(fresh, monkeypatch):
    spec = {"states": ["x1", "x2"], "inputs": ["u"], "params": {"a": 2.0},
            "equations": {"dx1": "x2", "dx2": "-a*sin(x1) + u"}}
    EquationPlant(spec)
    EquationPlant(dict(spec, params={"a": 3.0}))  # another value: the same products
    assert len(_entries(fresh, "plant-f")) == 1
    EquationPlant(dict(spec, equations={"dx1": "x2", "dx2": "-a*sin(x1) + 2*u"}))
    EquationPlant(dict(spec, params={"b": 2.0}, equations={"dx1": "x2",
                                                           "dx2": "-b*sin(x1) + u"}))
    assert len(_entries(fresh, "plant-f")) == 3
    key = _cache.entry_key("plant-f", "material")
    monkeypatch.setattr(_cache, "_versions", lambda numeric: (("sympy", "0.0"),))
    assert _cache.entry_key("plant-f", "material") != key


def test_the_cache_can_be_turned_off(fresh, monkeypatch):
    monkeypatch.setenv(_cache.SWITCH, "0")
    load_config(PAPER_TOML).plant.c_source()
    assert not fresh.exists() or not list(fresh.iterdir())


# -- nothing loaded is trusted ------------------------------------------------------------
def _damage_flip(entry: Path) -> None:
    data = bytearray(entry.read_bytes())
    data[len(data) // 2] ^= 0x01
    entry.write_bytes(bytes(data))


def _damage_truncate(entry: Path) -> None:
    entry.write_bytes(entry.read_bytes()[:50])


def _damage_empty(entry: Path) -> None:
    entry.write_bytes(b"")


def _damage_no_sidecar(entry: Path) -> None:
    entry.with_suffix(".sha256").unlink()


def _damage_sidecar(entry: Path) -> None:
    entry.with_suffix(".sha256").write_text("0" * 64 + "\n")


def _damage_not_json(entry: Path) -> None:
    _rewrite(entry, b"\x80not json")


def _damage_other_key(entry: Path) -> None:
    doc = json.loads(entry.read_bytes())
    doc["key"] = "0" * 64
    _rewrite(entry, json.dumps(doc).encode())


def _damage_link(entry: Path) -> None:
    target = entry.with_name("elsewhere.json")
    entry.rename(target)
    entry.symlink_to(target)  # the bytes are right, but a link is not followed


KINDS = ["plant-f", "plant-sdc", "plant-jacobian", "plant-c", "sector"]
DAMAGES = [(damage, kind) for damage in (_damage_flip, _damage_truncate, _damage_sidecar)
           for kind in KINDS]
DAMAGES += [(damage, "plant-f") for damage in (_damage_empty, _damage_no_sidecar,
                                                _damage_not_json, _damage_other_key, _damage_link)]


@pytest.mark.parametrize("damage, kind", DAMAGES,
                         ids=[f"{d.__name__.removeprefix('_damage_')}-{k}" for d, k in DAMAGES])
def test_a_damaged_entry_is_derived_again(warm, fresh, kind, damage):
    (entry,) = _entries(fresh, kind)
    damage(entry)
    _forget()
    _assert_close(warm[SECTOR_TOML], _products(load_config(SECTOR_TOML)))  # silently
    (entry,) = _entries(fresh, kind)  # and rewritten
    assert not entry.is_symlink()
    assert json.loads(entry.read_bytes())["key"] != "0" * 64
    assert _cache.load(kind, json.loads(entry.read_bytes())["key"]) is not None


MARK = "fuzzysmc-tampered"
#: evaluators that would do something else than arithmetic ({args}: the arguments, {touch}: a
#: file they would create)
EVIL = [
    "def _lambdifygenerated({args}):\n    return open({touch!r}, 'w')\n",
    "def _lambdifygenerated({args}):\n    return __import__('os').system('touch ' + {touch!r})\n",
    "def _lambdifygenerated({args}):\n    return sin.__globals__\n",
    "def _lambdifygenerated({args}):\n    return [c for c in ()]\n",
    "def _lambdifygenerated({args}):\n    return (lambda: 0)()\n",
    "def _lambdifygenerated({args}):\n    return a[0]\n",
    "def _lambdifygenerated({args}):\n    return a(1)\n",
    "def _lambdifygenerated({args}):\n    return sin(*a)\n",
    "def _lambdifygenerated({args}):\n    return 'text'\n",
    "def _lambdifygenerated({args}):\n    return exec\n",
    "import os\ndef _lambdifygenerated({args}):\n    return a\n",
    "def _lambdifygenerated({args}, z=open({touch!r}, 'w')):\n    return a\n",
    "@open({touch!r}, 'w')\ndef _lambdifygenerated({args}):\n    return a\n",
    "def _lambdifygenerated({args}):\n    open({touch!r}, 'w')\n    return a\n",
    "def other({args}):\n    return a\n",
    "def _lambdifygenerated({args}):\n    return a +\n",
]


def _evil(case: int, nargs: int, folder: Path) -> str:
    args = ", ".join(["a", *(f"b{k}" for k in range(nargs - 1))])
    return EVIL[case].format(args=args, touch=str(folder / MARK))


@pytest.mark.parametrize("case", range(len(EVIL)))
def test_a_tampered_evaluator_is_never_run(warm, fresh, case):
    """The recorded SHA-256 matches (rewritten with the entry), but the source is not an
    arithmetic evaluator: it is refused, derived again, and nothing of it runs."""
    (entry,) = _entries(fresh, "plant-f")
    evil = _evil(case, 14, fresh)  # t, 4 states, u, d, 7 parameters
    _edit(entry, lambda data: data.update(sources=[evil]))
    _forget()
    _assert_close(warm[PAPER_TOML], _products(load_config(PAPER_TOML)))
    assert not (fresh / MARK).exists()
    with pytest.raises(_cache.EntryError):
        _cache.numpy_function(evil, 14)
    assert not (fresh / MARK).exists()


@pytest.mark.parametrize("line", [
    '    out[0] = x[0]; system("rm -rf ~");',
    "    out[0] = x[0];\n}\nint main(void) { return 0; }\nstatic void g(double *out) {\n"
    "    out[0] = 0;",
    "    out[0] = x[0] /* a comment */;",
    "    out[0] = getenv(0);",
    "    out[0] = y[0];",
    '    out[0] = "text";',
    "#include <stdlib.h>\n    out[0] = x[0];",
    "    out[0] = x[0] = 1;",
])
def test_tampered_plant_c_is_refused(warm, fresh, line):
    (entry,) = _entries(fresh, "plant-c")
    _edit(entry, lambda data: data.update(lines=[line, *data["lines"][1:]]))
    _forget()
    _assert_close(warm[PAPER_TOML], _products(load_config(PAPER_TOML)))


def test_tampered_sector_entries_are_refused(warm, fresh):
    cold = warm[SECTOR_TOML]
    (entry,) = _entries(fresh, "sector")
    changes = [lambda d: d.update(code=['x[0]); system("id"); (0']),
               lambda d: d.update(code=d["code"][:-1]),
               lambda d: d.update(A=d["A"][:-1]),
               lambda d: d["premises"][0].update(entries=[["C", 0, 0, 1.0, 1.0]]),
               lambda d: d["premises"][0].pop("lo"),
               lambda d: d.update(check={"exact": True}),
               lambda d: d.update(evaluate="def _lambdifygenerated(x1, x2, x3, x4):\n"
                                           "    return [x1.real]\n")]
    original = entry.read_bytes()
    for change in changes:
        _rewrite(entry, original)
        _edit(entry, change)
        _forget()
        _assert_close(cold, _products(load_config(SECTOR_TOML)))


def test_the_checks_accept_what_the_printers_write():
    import sympy as sp

    from fuzzysmc._ccode import c_expr, c_lines

    x, y = sp.symbols("x y", real=True)
    funcs = [sp.sin, sp.cos, sp.tan, sp.exp, sp.log, sp.sqrt, sp.tanh, sp.sinh, sp.cosh,
             sp.asin, sp.acos, sp.atan, sp.Abs, sp.sinc, sp.sign]
    exprs = [f(x * y + 1) for f in funcs]
    exprs += [sp.diff(e, x) for e in exprs[:-3]]
    exprs += [x**2.5 + x ** sp.Rational(1, 3) + sp.pi * x + sp.Rational(1, 2) * y + 1e-20 * x
              + x**-5 + x**7 + sp.E + sp.sqrt(2)]
    fn = sp.lambdify((x, y), exprs, "numpy", dummify=True)
    portable_fn, source = _cache.portable(fn, 2)
    assert source is not None
    with np.errstate(all="ignore"):
        assert np.array_equal(np.array(fn(0.3, -0.7)), np.array(portable_fn(0.3, -0.7)))
    mapping = {x: "x[0]", y: "x[1]"}
    for e in exprs:
        _cache.check_c_expression(c_expr(e, mapping), {"x": 2})
    _cache.check_c_statements(c_lines(["out[0]", "out[1]"], exprs[:2], mapping),
                              {"x": 2}, frozenset(), 2)


@pytest.mark.parametrize("text", [
    "x[1] /??/\n* x[0] */ + x[2]",   # a trigraph comment: ??/ is a backslash under -std=c99
    "x[0] ??/\n/ x[1]",              # a line splice
    "x[1] - t++",                    # ++ is one C token, not two additions
    "x[0] --x[1]",
    "x[1000000] + x[0]",             # outside the array
    "p[3] * x[0]",                   # p holds 3 parameters: p[0] .. p[2]
    "x[0] <: 1 :>",                  # digraphs
    "x[0] << 2",
])
def test_c_that_passes_a_character_tokenizer_but_not_c_is_refused(text):
    """Review of the symbolic cache: C text that a single-character tokenizer accepts while C
    reads it otherwise (trigraphs, splices, maximal munch) or that reads outside an array."""
    with pytest.raises(_cache.EntryError):
        _cache.check_c_expression(text, {"x": 3, "u": 1, "d": 1, "p": 3}, frozenset({"t"}))


def test_the_printers_c_passes_the_check():
    _cache.check_c_expression("-x[1] + 2.5*sin(x[0])*x[2]/(1.0 + pow(x[1], 3)) - t",
                              {"x": 3}, frozenset({"t"}))


@pytest.mark.parametrize("body", ["sin(a0, out=a0)", "[0] * 10**12", "9**9**9**9 + a0",
                                  "a0 * (2**64)**(2**64)"])
def test_an_evaluator_that_mutates_or_hangs_is_refused(body):
    """Review: keywords other than select's default (out= writes the caller's array), list
    repetition and powers of constants alone are refused before anything is compiled."""
    source = f"def _lambdifygenerated(a0):\n    return {body}\n"
    with pytest.raises(_cache.EntryError):
        _cache.numpy_function(source, 1)
