"""The CLI's structure (issue «architecture», items 4 and 5): each subcommand defined once, the
export targets a registry, library messages naming arguments and the CLI naming flags."""

import ast
import re

import pytest

from conftest import PAPER_TOML, ROOT
from fuzzysmc import cli
from fuzzysmc.cli import main
from fuzzysmc.deploy import TARGETS, Target, get_target, target_names
from fuzzysmc.errors import InputError, OutputError, UncertifiedDesignError

SRC = ROOT / "src" / "fuzzysmc"


def _subparsers():
    parser = cli._build_parser()
    (action,) = [a for a in parser._actions if a.dest == "command"]
    return action.choices


# -- a command is defined once -----------------------------------------------------------------
def test_each_command_is_defined_once_with_its_handler():
    tree = ast.parse((SRC / "cli.py").read_text())
    registered = [node.args[0].value for node in ast.walk(tree)
                  if isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                  and node.func.id == "_command"]
    assert len(registered) == len(set(registered))
    subparsers = _subparsers()
    assert sorted(subparsers) == sorted(registered)
    handlers = set()
    for name, parser in subparsers.items():
        handler = parser.get_default("func")
        assert callable(handler) and handler.__module__ == "fuzzysmc.cli", name
        handlers.add(handler.__name__)
    # no second table of the commands (a dispatch dict, a list of handlers): a handler's name
    # appears only where it is defined, and a command's name only in its registration
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and node.id in handlers:
            pytest.fail(f"cli.py:{node.lineno}: {node.id} used outside its definition")
        if isinstance(node, (ast.Dict, ast.List, ast.Tuple, ast.Set)):
            items = node.keys if isinstance(node, ast.Dict) else node.elts
            names = {k.value for k in items if isinstance(k, ast.Constant)} & set(registered)
            assert len(names) < 2, f"cli.py:{node.lineno}: a table of commands {names}"


def test_report_and_reproduce_share_a_handler_with_their_own_default():
    subparsers = _subparsers()
    report, reproduce = subparsers["report"], subparsers["reproduce"]
    assert report.get_default("func") is reproduce.get_default("func")
    assert report.get_default("default_config") is None
    assert reproduce.get_default("default_config") == "examples/paper.toml"


def test_help_lists_every_command_in_order(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--help"])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    positions = [out.index(f"    {name}") for name in _subparsers()]
    assert positions == sorted(positions)


# -- export targets ------------------------------------------------------------------------------
def test_an_unknown_target_names_the_valid_ones():
    with pytest.raises(InputError) as err:
        get_target("zip")
    assert err.value.name == "target"
    assert str(err.value) == ("argument 'target': unknown target 'zip'; expected one of "
                              + ", ".join(TARGETS))
    assert target_names() == tuple(TARGETS) and set(TARGETS) >= {"c", "fmu", "plant-fmu"}
    for name, target in TARGETS.items():
        assert isinstance(target, Target) and target.name == name and get_target(name) is target
        assert target.doc and target.source and target.files


def test_every_target_is_listed_in_the_help_of_export(capsys):
    with pytest.raises(SystemExit):
        main(["export", "--help"])
    out = " ".join(capsys.readouterr().out.split())  # argparse wraps the lines
    assert "--target {" + ",".join(TARGETS) + "}" in out
    for target in TARGETS.values():
        assert f"{target.name}: {target.doc}" in out
    # and argparse refuses another name, listing them
    with pytest.raises(SystemExit) as stop:
        main(["export", str(PAPER_TOML), "--target", "zip", "--out", "o"])
    assert stop.value.code == 2
    assert ", ".join(map(repr, TARGETS)) in capsys.readouterr().err


def test_a_target_declares_its_files_and_checks_the_prefix():
    assert get_target("c").file_names("ctl") == ("ctl.h", "ctl.c")
    assert get_target("plant-fmu").file_names("p") == ("p.fmu",)
    with pytest.raises(InputError, match="C identifier"):
        get_target("fmu").file_names("my-ctl")


def test_a_target_refuses_the_arguments_that_do_not_apply():
    plant = get_target("plant-fmu")
    plant.check(design=None, period=None, precision=None, allow_uncertified=False)
    with pytest.raises(InputError) as err:
        plant.check(design=None, period=1e-3, precision=None, allow_uncertified=False)
    assert err.value.name == "period" and "--" not in str(err.value)
    assert "does not apply to target='plant-fmu'" in str(err.value)
    with pytest.raises(InputError, match="export it in double precision"):
        get_target("fmu").check(precision="float")
    get_target("fmu").check(precision="double")
    get_target("c").check(precision="float", period=1e-3, design="d.json")


def test_a_new_target_is_one_registry_entry(tmp_path, capsys, monkeypatch):
    """A target added to the registry (here a header-only C target) is a choice of the CLI,
    listed in its help, and written by it, with nothing else changed."""
    from fuzzysmc.deploy import controller_c

    def header_only(spec, *, prefix, period, precision="double", provenance=""):
        c = controller_c(spec, period=period, prefix=prefix, precision=precision,
                         provenance=provenance)
        return {f"{prefix}.h": c.header}

    extra = Target("c-header", doc="only the header of the C99 controller",
                   source="ISO/IEC 9899:1999 (C99)", subject="controller",
                   files=("{prefix}.h",), default_prefix="hdr", build=header_only)
    monkeypatch.setitem(TARGETS, extra.name, extra)
    with pytest.raises(SystemExit):
        main(["export", "--help"])
    assert "c-header: only the header" in " ".join(capsys.readouterr().out.split())
    out = tmp_path / "o"
    assert main(["export", str(PAPER_TOML), "--target", "c-header", "--out", str(out),
                 "--period", "1e-3"]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out / 'hdr.h'}"
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["hdr.h"]
    assert "hdr_step" in (out / "hdr.h").read_text()


def test_a_target_that_builds_other_files_than_it_declares_is_a_bug(tmp_path):
    wrong = Target("wrong", doc="d", source="s", subject="plant", files=("{prefix}.fmu",),
                   default_prefix="w", build=lambda plant, *, prefix: {f"{prefix}.zip": b""})
    with pytest.raises(RuntimeError, match="fuzzysmc bug"):
        wrong.write(tmp_path, None, prefix="w")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(InputError, match="subject"):
        Target("odd", doc="d", source="s", subject="observer", files=(), default_prefix="o",
               build=dict)


# -- library messages name arguments, the CLI names flags -----------------------------------
def test_the_cli_prints_the_library_arguments_as_its_flags():
    cases = {
        "pass allow_uncertified=True to run it anyway": "pass --allow-uncertified to run it anyway",
        "try another solver (solver=\"scs\")": "try another solver (--solver scs)",
        "try another solver (solver='scs')": "try another solver (--solver scs)",
        "pass resume=True to continue it, or choose another out folder":
            "pass --resume to continue it, or choose another --out",
        "choose another out folder (or force=True)": "choose another --out (or --force)",
        "does not apply to target='plant-fmu' (the plant)": "does not apply to --target "
                                                            "plant-fmu (the plant)",
        # no flag of that name, or not a mention: kept
        "shape=True, another sweep folder, t* = 0.5": "shape=True, another sweep folder, t* = 0.5",
    }
    for library, printed in cases.items():
        assert cli._as_flags(library) == printed


def test_an_output_folder_error_names_out_and_the_cli_names_the_flag(tmp_path, capsys):
    from fuzzysmc._io import OutputFolder

    file = tmp_path / "a-file"
    file.write_text("mine\n")
    with pytest.raises(OutputError) as err:
        OutputFolder(file, "simulate").open()
    text = str(err.value)
    assert err.value.argument == "out" and "--" not in text
    assert text.endswith("is a file, not a folder; choose another out folder")
    assert main(["simulate", str(PAPER_TOML), "--out", str(file)]) == 2
    assert capsys.readouterr().err.strip() == (f"fuzzysmc: error: --out: {file}: is a file, not "
                                               "a folder; choose another --out")


def test_a_campaign_folder_error_names_resume(tmp_path, capsys):
    from fuzzysmc._io import OutputFolder, write_json_atomic
    from fuzzysmc.campaign import CampaignStore

    with OutputFolder(tmp_path / "c", "campaign") as folder:
        write_json_atomic(folder.path / "manifest.json", {})
    with OutputFolder(tmp_path / "c", "campaign") as folder, pytest.raises(OutputError) as err:
        CampaignStore(folder).check_mode(resume=False)
    assert "pass resume=True to continue it, or choose another out folder" in str(err.value)
    assert "--" not in str(err.value)


def test_an_uncertified_design_names_the_argument_and_the_cli_the_flag(paper_config, capsys):
    from fuzzysmc.design import design_paper, require_certified

    res = design_paper(paper_config.model, paper_config.design)
    assert not res.certified
    with pytest.raises(UncertifiedDesignError) as err:
        require_certified(res)
    assert "pass allow_uncertified=True to run it anyway" in str(err.value)
    assert "--" not in str(err.value)
    assert "pass --allow-uncertified to run it anyway" in cli._as_flags(str(err.value))


#: modules whose messages still name a CLI flag, left to their owners (none should remain)
_STILL_NAMING_FLAGS: set[str] = set()


def _docstrings(tree) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                ids.add(id(body[0].value))
    return ids


def test_no_library_message_names_a_flag_of_the_cli():
    flags = {option for parser in _subparsers().values() for action in parser._actions
             for option in action.option_strings if option.startswith("--")} - {"--help"}
    offenders = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        if rel == "cli.py" or rel in _STILL_NAMING_FLAGS:
            continue
        tree = ast.parse(path.read_text())
        docs = _docstrings(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                    and id(node) not in docs:
                for word in re.findall(r"(?<![\w-])--[a-z][a-z-]*", node.value):
                    if word in flags:
                        offenders.append(f"{rel}:{node.lineno} {word}")
    assert not offenders, "library messages naming CLI flags:\n" + "\n".join(offenders)
