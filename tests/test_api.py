"""The public API and the layering of the package (issue «api»)."""

import ast
import importlib
import inspect
import pkgutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import fuzzysmc
from conftest import ROOT
from fuzzysmc.errors import ConfigError, DimensionError, InputError

SRC = ROOT / "src" / "fuzzysmc"

#: the layers, lowest first; a module may import its own layer and the ones before it
LAYERS = (
    ("errors", "_io", "_json", "_expr", "_ccode", "_validate", "_options", "_registry", "_lazy", "_figures",
     "_symcache"),
    ("fuzzy",),
    ("plants",),
    ("modeling",),
    ("design",),
    ("control",),
    ("guarantee",),
    ("sim",),
    ("analysis",),
    ("campaign",),
    ("deploy",),
    ("config",),
    ("cli", "__main__", "__init__"),
)
RANK = {name: k for k, names in enumerate(LAYERS) for name in names}
SUBPACKAGES = ("fuzzy", "plants", "modeling", "design", "control", "guarantee", "sim",
               "analysis", "campaign", "deploy", "config")


def _layer_of(module: str) -> str:
    """``fuzzysmc.design._lmi`` -> ``design``; ``fuzzysmc`` -> ``__init__``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _modules():
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC.parent).with_suffix("")
        name = ".".join(rel.parts)
        is_pkg = name.endswith(".__init__")
        yield path, name.removesuffix(".__init__"), is_pkg


def _imports(path: Path, module: str, is_pkg: bool):
    """Every fuzzysmc module ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text())
    package = module.split(".") if is_pkg else module.split(".")[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
                if node.module is None:
                    for alias in node.names:
                        yield node.lineno, f"{target}.{alias.name}"
                    continue
            else:
                target = node.module or ""
            if target.split(".")[0] == "fuzzysmc":
                yield node.lineno, target
                for alias in node.names:  # a private module taken from its package
                    if alias.name.startswith("_") and not alias.name.startswith("__"):
                        yield node.lineno, f"{target}.{alias.name}"
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "fuzzysmc":
                    yield node.lineno, alias.name


def test_layers_import_only_downward():
    upward = []
    for path, module, is_pkg in _modules():
        mine = _layer_of(module) if module != "fuzzysmc" else "__init__"
        assert mine in RANK, f"{module}: add its layer to LAYERS"
        for line, target in _imports(path, module, is_pkg):
            theirs = _layer_of(target)
            if target == "fuzzysmc" or theirs not in RANK:  # the package or its attribute
                theirs = "__init__"
            if RANK[theirs] > RANK[mine]:
                upward.append(f"{path.relative_to(ROOT)}:{line} ({mine}) imports {target}")
    assert not upward, "upward imports:\n" + "\n".join(upward)


def test_the_layering_test_catches_an_upward_import(tmp_path):
    """The check above is not vacuous: a module of ``fuzzy`` importing ``sim`` is caught."""
    bad = tmp_path / "fuzzysmc" / "fuzzy" / "_bad.py"
    bad.parent.mkdir(parents=True)
    bad.write_text("from ..sim import simulate\n")
    found = [t for _, t in _imports(bad, "fuzzysmc.fuzzy._bad", False)]
    assert found == ["fuzzysmc.sim"] and RANK[_layer_of(found[0])] > RANK["fuzzy"]


def _private_reach(module: str, target: str) -> bool:
    """Whether ``target`` is a private module of another package than ``module``'s
    (``fuzzysmc.sim._engine`` from ``fuzzysmc.deploy._c``); the root layer's own modules
    (``fuzzysmc._io``...) are the base every package builds on, not another package's."""
    parts = target.split(".")
    return (len(parts) >= 3 and parts[1] in SUBPACKAGES and parts[2].startswith("_")
            and _layer_of(module) != parts[1])


def test_packages_import_each_other_through_public_names_only():
    """A package is used through the names of its ``__init__`` (issue «architecture», item 4):
    ``from ..sim import simulate``, never ``from ..sim._engine import simulate``."""
    reaching = []
    for path, module, is_pkg in _modules():
        for line, target in _imports(path, module, is_pkg):
            if _private_reach(module, target):
                reaching.append(f"{path.relative_to(ROOT)}:{line} imports {target}")
    assert not reaching, "imports of other packages' private modules:\n" + "\n".join(reaching)


def test_the_public_names_test_catches_a_private_import(tmp_path):
    bad = tmp_path / "fuzzysmc" / "deploy" / "_bad.py"
    bad.parent.mkdir(parents=True)
    bad.write_text("from ..sim._engine import run\nfrom ..sim import simulate\n"
                   "from .._io import OutputFolder\nfrom ._c import controller_c\n"
                   "from ..analysis import _plots as plots\n")
    found = [t for _, t in _imports(bad, "fuzzysmc.deploy._bad", False)
             if _private_reach("fuzzysmc.deploy._bad", t)]
    assert found == ["fuzzysmc.sim._engine", "fuzzysmc.analysis._plots"]


def _calls(path: Path, names: set[str]):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) \
                else None
            if name in names:
                yield node.lineno, name
        elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                and node.value.id == "sys" and node.attr in names:
            yield node.lineno, f"sys.{node.attr}"


def test_only_the_cli_prints_or_exits():
    offenders = []
    for path, module, _ in _modules():
        if _layer_of(module) in ("cli", "__main__"):
            continue
        for line, what in _calls(path, {"print", "exit", "stdout", "stderr"}):
            offenders.append(f"{path.relative_to(ROOT)}:{line} {what}")
    assert not offenders, "\n".join(offenders)


def test_config_errors_only_from_the_config_layer():
    offenders = []
    for path, module, _ in _modules():
        if _layer_of(module) in ("config", "cli", "errors"):
            continue
        for line, _ in _calls(path, {"ConfigError"}):
            offenders.append(f"{path.relative_to(ROOT)}:{line}")
    assert not offenders, "ConfigError raised below the config layer:\n" + "\n".join(offenders)


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_subpackages_are_importable_as_themselves(name):
    module = importlib.import_module(f"fuzzysmc.{name}")
    assert inspect.ismodule(getattr(fuzzysmc, name)) and getattr(fuzzysmc, name) is module
    assert module.__doc__ and module.__doc__.strip()


def test_modules_inside_subpackages_are_private():
    public = [m.name for pkg in SUBPACKAGES
              for m in pkgutil.iter_modules([str(SRC / pkg)]) if not m.name.startswith("_")]
    assert public == []


def _public_names():
    for owner in ("fuzzysmc", *(f"fuzzysmc.{p}" for p in SUBPACKAGES), "fuzzysmc.errors"):
        module = importlib.import_module(owner)
        for name in module.__all__:
            yield owner, name, getattr(module, name)


def test_every_public_name_exists_and_is_documented():
    undocumented = []
    for owner, name, obj in _public_names():
        if name.startswith("__") or not (inspect.isclass(obj) or callable(obj)):
            continue  # constants and registries are documented where they are defined
        if not (inspect.getdoc(obj) or "").strip():
            undocumented.append(f"{owner}.{name}")
    assert not undocumented, undocumented


def test_top_level_namespace_is_small_and_listed_once():
    names = [n for n in fuzzysmc.__all__ if n != "__version__"]
    assert len(names) == len(set(names)) and len(names) <= 40
    assert not set(names) & set(SUBPACKAGES)  # no name shadows a subpackage


# -- errors raised where they belong -------------------------------------------------------
def test_api_errors_name_the_argument_not_a_config_key(paper_config):
    from fuzzysmc import DesignOptions, SimulationOptions, simulate, smc_controller

    with pytest.raises(InputError) as err:
        DesignOptions(polish_fraction=2.0)
    assert str(err.value).startswith("DesignOptions.polish_fraction: expected a number in (0, 1)")
    assert not isinstance(err.value, ConfigError)
    res = fuzzysmc.design_surface(paper_config.model, paper_config.design)
    loop = smc_controller(paper_config.model, res, paper_config.controller)
    with pytest.raises(DimensionError) as err:
        simulate(paper_config.plant, loop, SimulationOptions(x0=(1.0, 2.0)))
    assert str(err.value) == "argument 'x0': expected 4 entries, got 2"


def test_shape_errors_are_dimension_errors():
    from fuzzysmc._validate import as_matrix

    with pytest.raises(DimensionError, match=r"argument 'B': expected shape \(4, 1\), got"):
        as_matrix([[1, 2]], key="B", rows=4, cols=1)
    with pytest.raises(DimensionError):
        fuzzysmc.TSModel(np.zeros((2, 3, 3)), np.zeros((2, 2, 1)), (0,), ())


def test_a_ts_plant_has_no_parameters(paper_config):
    plant = fuzzysmc.TSPlant(paper_config.model)
    with pytest.raises(InputError, match="argument 'm': a T-S model used as the plant"):
        plant.with_params(m=1.0)


def test_campaign_arguments_are_named_without_cli_flags(paper_config, tmp_path):
    with pytest.raises(InputError) as err:
        fuzzysmc.run_campaign(paper_config, tmp_path / "c", workers=0)
    assert str(err.value).startswith("argument 'workers'") and "--" not in str(err.value)


def test_the_cli_maps_errors_to_flags_and_keys(tmp_path, capsys):
    from fuzzysmc.cli import main

    paper = ROOT / "examples" / "paper.toml"
    assert main(["campaign", str(paper), "--out", str(tmp_path / "c"), "--workers", "0"]) == 2
    assert capsys.readouterr().err.strip() == "fuzzysmc: error: --workers: expected a number " \
        ">= 1, got 0"
    bad = tmp_path / "bad.toml"
    bad.write_text(paper.read_text().replace('cdot = "exact"', 'cdot = "exact"\nsample_period '
                                             '= 0.00015'))
    assert main(["simulate", str(bad), "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"fuzzysmc: error: {bad}: key 'controller.sample_period': ")


def test_design_error_is_raised_by_a_failing_baseline():
    from fuzzysmc.design import lqr_gain
    from fuzzysmc.errors import DesignError

    A = np.array([[1.0, 0.0], [0.0, 2.0]])  # unstable and uncontrollable through B
    with pytest.raises(DesignError, match="Riccati"):
        lqr_gain(A, np.array([[1.0], [0.0]]))


# -- a repository that stands on its own -----------------------------------------------------
def test_no_reference_leaves_the_repository():
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.split()
    offenders = []
    for rel in tracked:
        if not rel.endswith((".py", ".md", ".toml", ".txt", ".cfg", ".rst", ".ipynb")) \
                or rel == "tests/test_api.py":
            continue
        text = (ROOT / rel).read_text(errors="replace")
        for needle in ("../shared", "NOTES.md", "shared/paper"):
            if needle in text:
                offenders.append(f"{rel}: {needle}")
    assert not offenders, offenders
