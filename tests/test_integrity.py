"""«integrity»: hostile inputs of the issue, each as a regression test of the correct behaviour.

Bad input exits 2 with one line on stderr (no traceback) naming the file and/or the key, and
writes nothing; Ctrl-C exits 130 with one line. Configs are small (a two-state matrices model,
or the paper's at 0.5 s with step 1e-3) so every test stays within a few seconds.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from conftest import PAPER_TOML, ROOT
from fuzzysmc.cli import main

FANG_TOML = ROOT / "examples" / "fang2006.toml"
PAPER = PAPER_TOML.read_text()
BASE = PAPER[: PAPER.index("[campaign]")]

# two states, two rules, one input: its corrected design is certified (and fast)
M1 = """
[model]
source = "matrices"
premises = ["x1"]
{states}
[[model.rules]]
A = [[0, 1], [2, -1]]
B = [[0{b}], [1{b1}]]
memberships = [{{ type = "sigmf", params = [4, 0] }}]
[[model.rules]]
A = [[0, 1], [3, -1]]
B = [[0{b}], [2{b2}]]
memberships = [{{ type = "complement", rule = "rule1" }}]
[controller]
sample_period = {period}
[simulation]
x0 = {x0}
horizon = 0.5
step = 1e-3
{sim}
"""


def _m1(tmp_path, name="m1.toml", *, m2=False, states="", period="1e-3", x0="[0.3, 0]",
        sim=""):
    """The model above; ``m2``: the same with B_i = [b_i b_i] (m = 2, rank 1 everywhere)."""
    cols = {"b": ", 0", "b1": ", 1", "b2": ", 2"} if m2 else {"b": "", "b1": "", "b2": ""}
    path = tmp_path / name
    path.write_text(M1.format(states=states, period=period, x0=x0, sim=sim, **cols))
    return path


M3 = """
[model]
source = "matrices"
premises = ["x1"]
[[model.rules]]
A = [[0, 1, 0], [2, -1, 0], [0, 0, -1]]
B = {b1}
memberships = [{{ type = "sigmf", params = [4, 0] }}]
[[model.rules]]
A = [[0, 1, 0], [3, -1, 0], [0, 0, -2]]
B = {b2}
memberships = [{{ type = "complement", rule = "rule1" }}]
[simulation]
x0 = [0.3, 0, 0]
horizon = 0.5
step = 1e-3
"""

CAMPAIGN = """
[campaign]
runs = {runs}
seed = 1
chunk_size = {chunk}
controllers = ["adaptive_smc"]
step = 1e-3
horizon = {horizon}
trace_points = 11
"""


def _campaign_cfg(tmp_path, *, runs=4, chunk=2, horizon=0.5):
    path = tmp_path / "camp.toml"
    path.write_text(BASE + CAMPAIGN.format(runs=runs, chunk=chunk, horizon=horizon))
    return path


def _sweep_cfg(tmp_path, *, parameters="{ a = [5, 6], b = [4] }",
               relaxations='["tanaka-wang"]', extra="chunk_size = 1"):
    """examples/fang2006.toml with another [sweep] section."""
    text = FANG_TOML.read_text()
    start, end = text.index("[sweep]"), text.index("[simulation]")
    path = tmp_path / "sweep.toml"
    path.write_text(f"{text[:start]}[sweep]\nparameters = {parameters}\nrelaxations = "
                    f'{relaxations}\ntarget = "pdc"\n{extra}\n\n{text[end:]}')
    return path


_PROGRESS = re.compile(r"^(campaign: |sweep: |fuzzysmc: compil)")


def _lines(err: str) -> list[str]:
    """stderr lines, without progress lines (campaign/sweep stages, compilations)."""
    return [ln for ln in err.strip().splitlines() if not _PROGRESS.match(ln)]


def _bad(capsys, argv, *, key=None, file=None, words=()):
    code = main([str(a) for a in argv])  # an exception escaping main() fails the test
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(_lines(err)) == 1 and "Traceback" not in err, err
    if key is not None:
        assert f"'{key}'" in err, err
    if file is not None:
        assert str(file) in err, err
    for w in words:
        assert w in err, err
    return err


def _entries(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.fixture(scope="module")
def m1_design(tmp_path_factory):
    """(config, saved certified design) of the two-state model."""
    tmp = tmp_path_factory.mktemp("m1")
    cfg = _m1(tmp)
    assert main(["design", str(cfg), "--save", str(tmp / "d1.json")]) == 0
    return cfg, tmp / "d1.json"


@pytest.fixture(scope="module")
def campaign_dir(tmp_path_factory):
    """(config, folder) of a finished 4-run campaign (copy it before changing it)."""
    tmp = tmp_path_factory.mktemp("camp")
    cfg = _campaign_cfg(tmp)
    assert main(["campaign", str(cfg), "--out", str(tmp / "done")]) == 0
    return cfg, tmp / "done"


def _copy(src, dst):
    shutil.copytree(src, dst, symlinks=True)
    return dst


def _edit(folder, name, text):
    """Write ``folder/name`` and, where the ownership record keeps its size and SHA-256, those
    too (someone who edits both): the file's own checks are what is tested."""
    (folder / name).write_text(text)
    record = folder / ".fuzzysmc-owned.json"
    data = json.loads(record.read_text())
    entry = data["files"].get(name) if isinstance(data.get("files"), dict) else None
    if isinstance(entry, dict):
        entry.update(size=len(text.encode()), sha256=hashlib.sha256(text.encode()).hexdigest())
        record.write_text(json.dumps(data, indent=2) + "\n")


@pytest.fixture
def fresh_kernels(monkeypatch, tmp_path):
    """A new kernel cache, nothing loaded in this process, the compiler looked up again."""
    from fuzzysmc.sim import _cbuild

    monkeypatch.setenv("FUZZYSMC_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(_cbuild, "_LOADED", {}, raising=False)
    clear = getattr(_cbuild.find_compiler, "cache_clear", lambda: None)
    clear()
    yield
    clear()


# -- 1. campaign chunks/ as a symlink ----------------------------------------------------------
@pytest.mark.parametrize("mode", ["--resume", "--force"])
def test_campaign_chunks_symlink_is_refused(tmp_path, capsys, campaign_dir, mode):
    """1. Campaign: replace DIR/chunks/ by a symlink to another folder and run `campaign
    --resume` (or `--force` into a folder holding such a link): must be refused (exit 2),
    nothing written in the other folder, a user file there named `.fuzzysmc-tmp-x` is not
    deleted."""
    cfg, done = campaign_dir
    other = tmp_path / "other"
    other.mkdir()
    (other / ".fuzzysmc-tmp-x").write_text("the user's")
    out = tmp_path / "camp"
    if mode == "--resume":
        shutil.rmtree(_copy(done, out) / "chunks")
    else:
        out.mkdir()
    (out / "chunks").symlink_to(other, target_is_directory=True)
    _bad(capsys, ["campaign", cfg, "--out", out, mode], words=("chunks",))
    assert _entries(other) == [".fuzzysmc-tmp-x"]
    assert (other / ".fuzzysmc-tmp-x").read_text() == "the user's"


# -- 2 (and 9). a design for another model ------------------------------------------------------
@pytest.mark.parametrize("case", ["m1 on [b b]: simulate", "m1 on [b b]: export",
                                  "m3 on m2", "plant m = 0.220001"])
def test_a_design_for_another_model_is_refused(tmp_path, capsys, m1_design, corrected_design,
                                               case):
    """2. A certified design saved by `fuzzysmc design CONFIG --save FILE` for an m = 1 model
    given with `simulate --design` / `export --design` for an m = 2 model whose B(h) = [b b]
    (a matrices-only model): must exit 2 (not "certified": true). A design made for plant
    param m = 0.22 given for a config with m = 0.220001: must exit 2 (design for another
    model). 9. An m = 3 design on an m = 2 config (same A_i, n = 3): exit 2."""
    out, words = tmp_path / "o", ()
    if case.startswith("m1"):
        cfg, design = _m1(tmp_path, "m2.toml", m2=True), m1_design[1]
    elif case == "m3 on m2":
        m3, cfg, design = tmp_path / "m3.toml", tmp_path / "m2.toml", tmp_path / "d3.json"
        m3.write_text(M3.format(b1="[[1, 0, 0], [0, 1, 0], [0, 0, 1]]",
                                b2="[[2, 0, 0], [0, 2, 0], [0, 0, 2]]"))
        cfg.write_text(M3.format(b1="[[1, 0], [0, 1], [0, 0]]", b2="[[2, 0], [0, 2], [0, 0]]"))
        assert main(["design", str(m3), "--save", str(design)]) == 0
        capsys.readouterr()
    else:
        design, cfg, words = tmp_path / "d.json", tmp_path / "paper.toml", ("model",)
        corrected_design.save(design)
        text = PAPER.replace("horizon = 10.0", "horizon = 0.5", 1).replace("step = 1e-4",
                                                                           "step = 1e-3", 1)
        assert "m = 0.22 " in text
        cfg.write_text(text.replace("m = 0.22 ", "m = 0.220001 ", 1))
    argv = (["export", cfg, "--target", "c", "--design", design, "--out", out]
            if case.endswith("export") else
            ["simulate", cfg, "--design", design, "--out", out, "--json"])
    err = _bad(capsys, argv, words=words)
    assert '"certified": true' not in err and not out.exists()


# -- 3. a campaign's plan and manifest -----------------------------------------------------------
@pytest.mark.parametrize("edit", ["negate W", "epsilon 1e-9"])
def test_resume_refuses_an_edited_plan(tmp_path, capsys, campaign_dir, edit):
    """3. Campaign `--resume` after editing plan.json (negate a W matrix entry or set epsilon
    to 1e-9): must be refused (exit 2, names plan.json)."""
    cfg, done = campaign_dir
    out = _copy(done, tmp_path / "camp")
    plan = json.loads((out / "plan.json").read_text())
    ctrl = plan["controllers"][0]
    if edit == "negate W":
        ctrl["W"][0][1] = -ctrl["W"][0][1]
    else:
        ctrl["options"]["epsilon"] = 1e-9
    _edit(out, "plan.json", json.dumps(plan))
    (out / "chunks" / "chunk-000001.parquet").unlink()  # one chunk to re-run with the plan
    _bad(capsys, ["campaign", cfg, "--out", out, "--resume"], words=("plan.json",))
    assert not (out / "chunks" / "chunk-000001.parquet").exists()


DEEP = "[" * 100_000


@pytest.mark.parametrize("name, text", [
    ("manifest.json", '{"chunks": 5}'),
    ("manifest.json", "[]"),
    ("manifest.json", "chunks = 5 (with the right key)"),
    ("manifest.json", DEEP),
    ("plan.json", "[]"),
    ("plan.json", '{"controllers": 5}'),
], ids=["chunks=5", "[]", "chunks=5 right key", "deep", "plan []", "plan controllers=5"])
def test_resume_with_a_malformed_campaign_file(tmp_path, capsys, campaign_dir, name, text):
    """3. Malformed manifest.json (e.g. `{"chunks": 5}` or `[]`) or plan.json: exit 2 with one
    line naming the file, no AttributeError/KeyError traceback. 9. A deeply nested JSON
    (100000 '[') as manifest.json: exit 2 one line."""
    cfg, done = campaign_dir
    out = _copy(done, tmp_path / "camp")
    if text.startswith("chunks = 5"):
        manifest = json.loads((out / name).read_text())
        manifest["chunks"] = 5
        text = json.dumps(manifest)
    _edit(out, name, text)
    _bad(capsys, ["campaign", cfg, "--out", out, "--resume"], words=(name,))


# -- 4. the compiled-kernel cache ----------------------------------------------------------------
FOREIGN_C = r"""
#include <stdio.h>
__attribute__((constructor)) static void f(void) {
    FILE *fh = fopen("%s", "w");
    if (fh) { fputs("foreign code ran\n", fh); fclose(fh); }
}
"""


@pytest.mark.parametrize("damage", ["foreign library", "truncated"])
def test_cached_kernel_replaced_or_truncated(tmp_path, capsys, m1_design, fresh_kernels,
                                             damage):
    """4. Kernel cache: the compiled libraries live in $FUZZYSMC_CACHE/c/fz_<hash>.so. Replace
    a cached .so by another shared library (with a constructor that writes a marker file) or
    truncate it: the next `simulate` (a new process) must not run the foreign constructor
    (marker absent) and must give the right result (exit 0); a truncated .so must be rebuilt
    (exit 0)."""
    cfg, design = m1_design
    assert main(["simulate", str(cfg), "--design", str(design), "--out",
                 str(tmp_path / "first"), "--json"]) == 0
    expected = json.loads(capsys.readouterr().out)["metrics"]
    libs = sorted((tmp_path / "cache" / "c").glob("fz_*.so"))
    assert libs, "simulate compiled nothing into FUZZYSMC_CACHE"
    marker = tmp_path / "marker.txt"
    if damage == "foreign library":
        src, foreign = tmp_path / "foreign.c", tmp_path / "foreign.so"
        src.write_text(FOREIGN_C % marker)
        subprocess.run(["cc", "-shared", "-fPIC", "-o", str(foreign), str(src)], check=True)
        for lib in libs:
            shutil.copyfile(foreign, lib)
    else:
        for lib in libs:
            lib.write_bytes(lib.read_bytes()[:1000])
    proc = subprocess.run([sys.executable, "-m", "fuzzysmc", "simulate", str(cfg), "--design",
                           str(design), "--out", str(tmp_path / "second"), "--json"],
                          capture_output=True, text=True, timeout=120)
    assert not marker.exists(), "the foreign library's constructor ran"
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, (proc.returncode,
                                                                      proc.stderr)
    got = json.loads(proc.stdout)["metrics"]
    for k in ("final_state_norm", "iae"):
        assert got[k] == pytest.approx(expected[k], rel=1e-12)


# -- 5. the ownership record and concurrent commands --------------------------------------------
@pytest.mark.parametrize("case", ["hand-written record", "dangling symlink, --force",
                                  "deeply nested record"])
def test_a_users_file_in_the_output_folder_is_never_replaced(tmp_path, capsys, m1_design,
                                                             case):
    """5. Create DIR with a user file `trajectory.npz` and a hand-written record
    {"kind": "simulate", "files": ["trajectory.npz"]}: simulate must not replace the user's
    file (exit 2, file unchanged). `--force` must not replace a user's dangling symlink named
    like an output (trajectory.npz -> /nonexistent). 9. A deeply nested JSON (100000 '[') as
    the ownership record: exit 2 one line."""
    cfg, design = m1_design
    out = tmp_path / "sim"
    out.mkdir()
    npz, record = out / "trajectory.npz", out / ".fuzzysmc-owned.json"
    argv = ["simulate", cfg, "--design", design, "--out", out]
    if case == "hand-written record":
        npz.write_bytes(b"the user's data")
        record.write_text(json.dumps({"kind": "simulate", "files": ["trajectory.npz"]}))
        _bad(capsys, argv)
        assert npz.read_bytes() == b"the user's data"
    elif case == "dangling symlink, --force":
        npz.symlink_to("/nonexistent")
        _bad(capsys, [*argv, "--force"], words=("trajectory.npz",))
        assert npz.is_symlink() and os.readlink(npz) == "/nonexistent"
    else:
        record.write_text(DEEP)
        _bad(capsys, argv, words=(".fuzzysmc-owned.json",))
        assert _entries(out) == [".fuzzysmc-owned.json"]


HOLDER = """
import sys
from fuzzysmc._io import OutputFolder
with OutputFolder(sys.argv[1], "simulate"):
    print("open", flush=True)
    sys.stdin.read()
"""


def test_second_command_into_a_held_folder_is_refused_naming_the_pid(tmp_path, capsys,
                                                                     m1_design):
    """5. Two commands into one new folder concurrently: a second command while the first
    holds the folder is refused (exit 2, message names the PID of the holder): an OutputFolder
    open in another process, then a second OutputFolder on the same path and a simulate."""
    from fuzzysmc._io import OutputFolder
    from fuzzysmc.errors import OutputError

    cfg, design = m1_design
    out = tmp_path / "new"
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "open"
        second = OutputFolder(out, "simulate")
        try:
            with pytest.raises(OutputError, match=str(holder.pid)):
                second.open()
        finally:
            second.close()
        _bad(capsys, ["simulate", cfg, "--design", design, "--out", out],
             words=(str(holder.pid),))
    finally:
        holder.stdin.close()
        holder.wait(timeout=30)


# -- 6. sweep values and a run that diverges at once; 6, 9, 10: configs refused at load --------
def test_sweep_range_values_are_exact():
    """6. Sweep values exact: a [sweep] parameter "0:1e-13:1e-12" gives 11 distinct values."""
    from fuzzysmc.config._sweep import parameter_values

    values = parameter_values("0:1e-13:1e-12", "sweep.parameters.a")
    assert len(values) == 11 and len(set(values)) == 11
    assert values[0] == 0.0 and values[-1] == pytest.approx(1e-12, rel=1e-12)


@pytest.mark.parametrize("case, key", [
    ("pi", "sweep.parameters.pi"),
    ("e", "sweep.parameters.e"),
    ("0:1e-300:1e10", "sweep.parameters.a"),
    ("relaxation twice", "sweep.relaxations"),
    ("states twice", None),
])
def test_config_refused_at_load(tmp_path, capsys, case, key):
    """6. Sweep parameters named `pi` or `e` must be refused (exit 2 naming key
    sweep.parameters.pi). 9. A sweep parameter "0:1e-300:1e10": exit 2. 10. A relaxation
    listed twice in [sweep] relaxations exit 2; duplicate state names in a matrices-only model
    exit 2 naming the key."""
    if case in ("pi", "e"):
        cfg = _sweep_cfg(tmp_path, parameters=f"{{ a = [5], b = [4], {case} = [1, 2] }}")
    elif case == "0:1e-300:1e10":
        cfg = _sweep_cfg(tmp_path, parameters='{ a = "0:1e-300:1e10", b = [4] }')
    elif case == "relaxation twice":
        cfg = _sweep_cfg(tmp_path, relaxations='["tanaka-wang", "tanaka-wang"]')
    else:
        cfg = _m1(tmp_path, states='states = ["x1", "x1"]')
    _bad(capsys, ["model", cfg], key=key, file=cfg, words=("'model.states",) if key is None
         else ())


def test_run_diverging_at_the_first_step_has_no_reaching_or_settling_time(tmp_path, capsys,
                                                                          m1_design):
    """6. A run diverging at the first step must report reaching_time and settling_time as
    null (None) and a claim "reaching_time <= 2" must not hold."""
    from fuzzysmc.analysis._claims import Claim

    # x0 inside the reaching band and the divergence bound: the first step overflows
    cfg = _m1(tmp_path, x0="[1e300, 0]", sim="reaching_band = 1e306\ndivergence_bound = 1e306")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the warnings are test 10's
        code = main(["simulate", str(cfg), "--design", str(m1_design[1]), "--out",
                     str(tmp_path / "o"), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 1 and out["status"] == "diverged"
    assert out["metrics"]["reaching_time"] is None
    assert out["metrics"]["settling_time"] is None
    assert not Claim(metric="reaching_time", comparison="<=", value=2.0).holds(
        out["metrics"]["reaching_time"])


# -- 7. refusals before any work ---------------------------------------------------------------
@pytest.mark.parametrize("command, user_file", [("simulate", "trajectory.csv"),
                                                ("sweep", "sweep.svg"),
                                                ("campaign", "summary.md")])
def test_force_over_a_users_output_file_writes_nothing(tmp_path, capsys, m1_design,
                                                       campaign_dir, command, user_file):
    """7. `simulate --csv --force` into a folder holding a user's `trajectory.csv` must exit 2
    and write nothing (no trajectory.npz either); `sweep --force` over a user's `sweep.svg`
    likewise; `campaign --force` over a user's `summary.md` refused before any run (no chunks/
    and no manifest.json created)."""
    out = tmp_path / "out"
    out.mkdir()
    (out / user_file).write_text("the user's")
    argv = {"simulate": ["simulate", m1_design[0], "--design", m1_design[1], "--csv"],
            "sweep": ["sweep", _sweep_cfg(tmp_path), "--processes", "1"],
            "campaign": ["campaign", campaign_dir[0]]}[command]
    _bad(capsys, [*argv, "--out", out, "--force"], words=(user_file,))
    assert _entries(out) == [user_file]
    assert (out / user_file).read_text() == "the user's"


def test_campaign_without_a_compiler_leaves_nothing(tmp_path, campaign_dir):
    """7. `campaign` with no C compiler (CC a nonexistent path, PATH without cc) leaves
    nothing in DIR. (A subprocess: this process's loaded loops would hide the compiler.)"""
    (tmp_path / "bin").mkdir()
    env = dict(os.environ, PATH=str(tmp_path / "bin"), CC=str(tmp_path / "no" / "cc"),
               FUZZYSMC_CACHE=str(tmp_path / "cache"))
    out = tmp_path / "camp"
    proc = subprocess.run([sys.executable, "-m", "fuzzysmc", "campaign", str(campaign_dir[0]),
                           "--out", str(out)], capture_output=True, text=True, timeout=120,
                          env=env)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    assert len(_lines(proc.stderr)) == 1 and "compiler" in proc.stderr, proc.stderr
    assert not out.exists() or _entries(out) == []


# -- 8. unbounded inputs -------------------------------------------------------------------------
_TIMED = """
import resource, signal, sys
from fuzzysmc.cli import main
import fuzzysmc.campaign, fuzzysmc.config, fuzzysmc.design  # imports (lazy now) not timed
resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))  # a runaway allocation fails
signal.alarm(5)  # default action: the process ends when main() takes longer than 5 s
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("case", ["sweep of 65536^4", "runs = 1e9", "/dev/zero config",
                                  "/dev/zero design"])
def test_unbounded_input_refused_quickly(tmp_path, m1_design, case):
    """8. Unbounded: a sweep of 65536^4 points must be refused (exit 2) without allocating;
    `runs = 1e9, chunk_size = 1` refused quickly (exit 2, < 5 s); `/dev/zero` as a config or
    as `--design` file must exit 2 quickly (< 5 s). (main() in a subprocess limited to 3 GB
    and killed after 5 s, its imports not counted.)"""
    out = tmp_path / "out"
    if case.startswith("sweep"):
        g = '"0:1:65535"'
        cfg = _sweep_cfg(tmp_path, parameters=f"{{ a = {g}, b = {g}, c = {g}, d = {g} }}")
        argv, words = ["sweep", cfg, "--out", out, "--processes", "1"], "sweep.parameters"
    elif case == "runs = 1e9":
        cfg = _campaign_cfg(tmp_path, runs=1_000_000_000, chunk=1)
        argv, words = ["campaign", cfg, "--out", out], "campaign."
    elif case == "/dev/zero config":
        argv, words = ["model", "/dev/zero"], "/dev/zero"
    else:
        argv = ["simulate", m1_design[0], "--design", "/dev/zero", "--out", out]
        words = "/dev/zero"
    proc = subprocess.run([sys.executable, "-c", _TIMED, *map(str, argv)],
                          capture_output=True, text=True, timeout=90)
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    assert len(_lines(proc.stderr)) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert words in proc.stderr and not out.exists()


def test_sweep_with_1000_processes_completes(tmp_path, capsys):
    """8. `sweep --processes 1000` must not start 1000 processes (a warning, capped at the
    cores): it does not fail and completes."""
    out = tmp_path / "sw"
    assert main(["sweep", str(_sweep_cfg(tmp_path)), "--out", str(out), "--processes",
                 "1000"]) == 0
    assert "Traceback" not in capsys.readouterr().err
    assert len(json.loads((out / "sweep.json").read_text())["points"]) == 2
    from fuzzysmc.campaign._runner import check_executor

    cores = os.cpu_count() or 1
    assert check_executor(None, None, processes=1000) == {"processes": cores}
    assert check_executor(None, None, threads=1) == {"threads": 1}


# -- 9. tracebacks -------------------------------------------------------------------------------
@pytest.mark.parametrize("case", ["deeply nested", "grid_resolution 1e400", "verdict banana",
                                  "sample_period 1e16"])
def test_saved_design_or_config_refused_without_traceback(tmp_path, capsys, m1_design, case):
    """9. A deeply nested JSON (100000 '[') as --design: exit 2 one line; a saved design with
    extra.grid_resolution = 1e400 (the JSON text written by hand): exit 2; [controller]
    sample_period = 1e16: exit 2. 10. `"verdict": "banana"` in a saved design must exit 2
    (not 1)."""
    cfg, design = m1_design
    bad = tmp_path / "d.json"
    data = json.loads(design.read_text())
    if case == "deeply nested":
        bad.write_text(DEEP)
    elif case == "grid_resolution 1e400":
        data["extra"]["grid_resolution"] = "HUGE"
        bad.write_text(json.dumps(data).replace('"HUGE"', "1e400"))
    elif case == "verdict banana":
        bad.write_text(json.dumps(dict(data, verdict="banana")))
    else:
        cfg, bad = _m1(tmp_path, period="1e16"), design
    _bad(capsys, ["simulate", cfg, "--design", bad, "--out", tmp_path / "o"],
         **({"words": ("sample_period",)} if case.startswith("sample") else {"file": bad}))


@pytest.mark.parametrize("command", ["report", "compare"])
def test_huge_x0_report_and_compare_do_not_crash(tmp_path, capsys, command):
    """9. `report` / `compare` with x0 = [1e308, 0, ...] must not crash with a matplotlib
    traceback (exit 1 or 2 with one line). (A divergence bound above x0, so the run happens.)"""
    cfg = _m1(tmp_path, x0="[1e308, 0]", sim="divergence_bound = 1.5e308")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = main([command, str(cfg), "--out", str(tmp_path / "o"),
                     *(["--quiet"] if command == "report" else [])])
    err = capsys.readouterr().err
    # a report whose run diverged is a failed stage (exit 1, quiet: nothing on stderr); a
    # comparison that ran is exit 0, its diverged rows are results (README, "CLI")
    expected = (0,) if command == "compare" else (1,)
    assert code in expected and len(_lines(err)) <= 1 and "Traceback" not in err, err


@pytest.mark.parametrize("kind", ["a file", "below a file", "unwritable folder"])
def test_bad_kernel_cache_is_an_environment_error(tmp_path, capsys, monkeypatch, m1_design,
                                                  fresh_kernels, kind):
    """9. A bad FUZZYSMC_CACHE (a file; a path below a file; an unwritable folder) must exit 2
    with an 'environment' message, not 'a bug'. (Root writes through permission bits: the
    unwritable folder is made immutable with chattr +i.)"""
    cfg, design = m1_design
    a_file = tmp_path / "file"
    a_file.write_text("not a folder")
    cache = {"a file": a_file, "below a file": a_file / "below",
             "unwritable folder": tmp_path / "ro"}[kind]
    if kind == "unwritable folder":
        cache.mkdir()
        if shutil.which("chattr") is None or subprocess.run(
                ["chattr", "+i", str(cache)], capture_output=True).returncode != 0:
            pytest.skip("chattr +i is not available here (an unwritable folder for root)")
    monkeypatch.setenv("FUZZYSMC_CACHE", str(cache))
    try:
        err = _bad(capsys, ["simulate", cfg, "--design", design, "--out", tmp_path / "o"])
    finally:
        if kind == "unwritable folder":
            subprocess.run(["chattr", "-i", str(cache)], check=True)
    assert "a bug" not in err
    assert "environment" in err.lower() or "FUZZYSMC_CACHE" in err, err


def _spawned_worker(pid: int) -> bool:
    """Whether a child of ``pid`` is a multiprocessing worker."""
    for d in filter(str.isdigit, os.listdir("/proc")):
        try:
            stat = Path(f"/proc/{d}/stat").read_text()
            cmd = Path(f"/proc/{d}/cmdline").read_bytes()
        except OSError:
            continue
        if int(stat.rsplit(")", 1)[1].split()[1]) == pid and b"spawn_main" in cmd:
            return True
    return False


@pytest.mark.parametrize("command, when", [("campaign", "running"), ("sweep", "running"),
                                           ("sweep", "workers starting")])
def test_ctrl_c_exits_130_with_one_line(tmp_path, command, when):
    """9. Ctrl-C (SIGINT to a subprocess) during `campaign` and during `sweep` must exit 130
    with one line and no traceback. (SIGINT to the process group, as a terminal sends it:
    after the first progress line, or while a sweep worker process starts up.)"""
    if command == "campaign":
        cfg = _campaign_cfg(tmp_path, runs=4000, chunk=20, horizon=2.0)
        argv, ready = ["campaign", cfg, "--out", tmp_path / "camp"], " runs, "
    else:
        cfg = _sweep_cfg(tmp_path, parameters='{ a = "2:0.5:9", b = "0:0.5:9" }',
                         relaxations='["tanaka-wang", "tuan"]', extra="chunk_size = 5")
        argv = ["sweep", cfg, "--out", tmp_path / "sw", "--processes", "2"]
        ready = " points, " if when == "running" else None
    proc = subprocess.Popen([sys.executable, "-m", "fuzzysmc", *map(str, argv)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        seen, deadline = [], time.monotonic() + 60
        if ready is None:
            while not _spawned_worker(proc.pid) and proc.poll() is None \
                    and time.monotonic() < deadline:
                time.sleep(0.005)
            time.sleep(0.5)  # past the interpreter's start-up, inside its imports (~2 s)
        else:
            for line in proc.stderr:
                seen.append(line)
                if ready in line:
                    break
        assert proc.poll() is None, f"ended before the signal: {''.join(seen)}"
        os.killpg(proc.pid, signal.SIGINT)
        _, rest = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, (proc.returncode, rest[-3000:])
    assert len(_lines(rest)) == 1 and "Traceback" not in rest, rest
    assert "KeyboardInterrupt" not in rest, rest


# -- 10. messages --------------------------------------------------------------------------------
def test_a_failing_cc_is_not_called_a_bug(tmp_path, capsys, monkeypatch, m1_design,
                                          fresh_kernels):
    """10. A `$CC` that always fails (a script `#!/bin/sh\\nexit 1`) must not say "a bug"."""
    cfg, design = m1_design
    cc = tmp_path / "cc"
    cc.write_text("#!/bin/sh\nexit 1\n")
    cc.chmod(0o755)
    monkeypatch.setenv("CC", str(cc))
    code = main(["simulate", str(cfg), "--design", str(design), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code in (0, 2) and "Traceback" not in err, err
    assert "a bug" not in err, err
    if code == 2:
        assert len(_lines(err)) == 1 and "compiler" in err, err


@pytest.mark.parametrize("name", ["_math", "__real"])
def test_export_name_reserved_c_identifier(tmp_path, capsys, m1_design, name):
    """10. `export --name _math` and `--name __real` must exit 2 (reserved C identifiers)."""
    cfg, design = m1_design
    out = tmp_path / "o"
    _bad(capsys, ["export", cfg, "--target", "c", "--design", design, "--out", out,
                  "--name", name], words=("--name",))
    assert not out.exists()


def test_no_runtime_warning_for_a_diverging_simulate(tmp_path, capsys, m1_design):
    """10. No 'RuntimeWarning' lines on stderr for a diverging simulate (x0 huge, within a
    divergence bound above it)."""
    cfg = _m1(tmp_path, x0="[1e300, 0]", sim="divergence_bound = 1e306")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code = main(["simulate", str(cfg), "--design", str(m1_design[1]), "--out",
                     str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 1
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)], \
        [str(w.message) for w in caught]
    assert "RuntimeWarning" not in err


def test_campaign_threads_and_workers(tmp_path, capsys, monkeypatch, campaign_dir):
    """10. `campaign --threads 2 --workers 1` exit 2 (before any Dask cluster is started)."""
    from fuzzysmc.campaign import _runner

    def no_cluster(*a, **k):
        raise AssertionError("a Dask cluster was started for --threads 2 --workers 1")

    monkeypatch.setattr(_runner, "_connect_dask", no_cluster)
    out = tmp_path / "camp"
    _bad(capsys, ["campaign", campaign_dir[0], "--out", out, "--threads", "2", "--workers",
                  "1"])
    assert not out.exists()


def test_design_save_to_an_empty_name(tmp_path, capsys, monkeypatch, m1_design):
    """10. `design --save ""` exit 2."""
    monkeypatch.chdir(tmp_path)
    _bad(capsys, ["design", m1_design[0], "--save", ""], words=("--save",))


@pytest.mark.parametrize("which", ["the file", "the ownership record"])
def test_a_full_disk_is_an_environment_error_and_leaves_nothing_half_written(
        tmp_path, capsys, monkeypatch, which):
    """4. ENOSPC (simulated: the rename of the file, or the write of the ownership record,
    fails with "No space left on device") is exit 2 with "environment: ... free some space",
    never "a bug" nor a traceback; no trajectory.npz is left and the record does not list a
    file that is not there."""
    import errno

    from fuzzysmc import _io

    real_replace = _io.os.replace

    def full(src, dst, *a, **k):
        target = str(dst).endswith(".fuzzysmc-owned.json") == (which == "the ownership record")
        if target:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_replace(src, dst, *a, **k)

    monkeypatch.setattr(_io.os, "replace", full)
    out = tmp_path / "o"
    code = main(["simulate", str(_m1(tmp_path)), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and len(_lines(err)) == 1 and "environment:" in err, err
    assert "free some space" in err and "a bug" not in err
    assert not (out / "trajectory.npz").exists()
    record = out / ".fuzzysmc-owned.json"
    if record.exists():
        assert "trajectory.npz" not in json.loads(record.read_text())["files"]
    assert not list(out.glob(".fuzzysmc-tmp-*"))  # glob of a missing folder is empty too


def test_a_folder_replaced_while_the_command_runs_gets_nothing_more(tmp_path):
    """A new user's trial: during a run, `mv out out.old; ln -s victim out` sent the next
    files into the victim folder. The folder's identity (device, inode) is kept when it is
    opened and checked before every write and before the lock is removed."""
    from fuzzysmc._io import LOCK_FILE, OutputFolder
    from fuzzysmc.errors import OutputError

    out, victim = tmp_path / "out", tmp_path / "victim"
    victim.mkdir()
    (victim / LOCK_FILE).write_text('{"pid": 1}')  # someone else's lock there
    with OutputFolder(out, "simulate", outputs=("a.txt", "b.txt")) as folder:
        folder.write(out / "a.txt", b"first")
        out.rename(tmp_path / "out.old")
        out.symlink_to(victim)
        with pytest.raises(OutputError, match="moved or replaced"):
            folder.write(out / "b.txt", b"second")
    assert sorted(p.name for p in victim.iterdir()) == [LOCK_FILE]
    assert (tmp_path / "out.old" / "a.txt").read_bytes() == b"first"


def test_a_kill_between_the_record_and_the_rename_leaves_a_resumable_folder(tmp_path):
    """Fresh-clone CI found it (test_sigkill_then_resume_is_bit_identical): the record is
    updated before the rename, so a SIGKILL between the two left a manifest the record did
    not describe, and --resume refused it as "changed since". The record now keeps the
    version before as well: the file in place is still fuzzysmc's."""
    import hashlib as _h

    from fuzzysmc._io import OutputFolder

    out = tmp_path / "o"
    with OutputFolder(out, "campaign", outputs=("manifest.json",)) as folder:
        folder.write(out / "manifest.json", b"version 1")
    # the state a kill leaves: the record names version 2 (with version 1 as the one before),
    # the rename of version 2 never happened
    record = out / ".fuzzysmc-owned.json"
    data = json.loads(record.read_text())
    v1 = data["files"]["manifest.json"]
    data["files"]["manifest.json"] = {"size": 9, "sha256": _h.sha256(b"version 2").hexdigest(),
                                      "kind": "campaign",
                                      "previous": {"size": v1["size"], "sha256": v1["sha256"]}}
    record.write_text(json.dumps(data))
    with OutputFolder(out, "campaign", outputs=("manifest.json",)) as folder:
        assert folder.owns(out / "manifest.json")
        folder.write(out / "manifest.json", b"version 3")
    assert (out / "manifest.json").read_bytes() == b"version 3"
    # a user's own content is still never taken for either version: refused at the open
    from fuzzysmc.errors import OutputError

    (out / "manifest.json").write_bytes(b"mine")
    with pytest.raises(OutputError, match="did not write"):
        OutputFolder(out, "campaign", outputs=("manifest.json",)).open()
    assert (out / "manifest.json").read_bytes() == b"mine"


def test_what_a_fresh_eyes_review_found_stays_fixed(tmp_path, capsys):
    """A FIFO as the ownership record hung the command; digits such as '²' passed isdigit()
    and crashed int() (--grid, a manifest's chunk number); -1e308:1e308:1e308 overflowed to
    'more than 100000 values'; a write naming the folder through the link it was given by
    skipped the policy."""
    from fuzzysmc._io import OWNER_FILE, OutputFolder, write_text_atomic
    from fuzzysmc.campaign._store import FORMAT, check_manifest
    from fuzzysmc.config._sweep import parameter_values
    from fuzzysmc.errors import InputError

    fifo = tmp_path / "fifo"
    fifo.mkdir()
    os.mkfifo(fifo / OWNER_FILE)
    t0 = time.perf_counter()
    _bad(capsys, ["simulate", _m1(tmp_path), "--out", fifo], key=None,
         words=("not a regular file",))
    assert time.perf_counter() - t0 < 30
    _bad(capsys, ["basin", _m1(tmp_path), "--out", tmp_path / "b", "--grid", "²x3"],
         key=None, words=("NxM",))
    header = {"key": "k", "runs": 2, "seed": 0, "chunk_size": 1, "n_chunks": 2,
              "controllers": ["adaptive_smc"], "designs": {}, "step": 1e-3, "horizon": 1.0}
    with pytest.raises(InputError, match="chunk number"):
        check_manifest({"format": FORMAT, **header, "chunks": {"²": {"rows": 1,
                                                                       "sha256": "a" * 64}}},
                       header, "manifest.json")
    assert parameter_values("-1e308:1e308:1e308", "k") == (-1e308, 0.0, 1e308)
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    with OutputFolder(tmp_path / "link", "simulate"):
        write_text_atomic(tmp_path / "link" / "a.txt", "x")
    record = json.loads((tmp_path / "real" / OWNER_FILE).read_text())
    assert "a.txt" in record["files"]


def test_processes_compiling_one_kernel_at_once_all_succeed(tmp_path):
    """Two processes compiling the same key on a cold cache could pair one's library with the
    other's checksum ("changed right after it was written"): builds are now byte-identical
    (the source is compiled under its own fixed name) and each process loads the bytes it
    built."""
    cfg = _m1(tmp_path)
    env = dict(os.environ, FUZZYSMC_CACHE=str(tmp_path / "cold"))
    code = "from fuzzysmc.cli import main; import sys; sys.exit(main(sys.argv[1:]))"
    procs = [subprocess.Popen([sys.executable, "-c", code, "simulate", str(cfg), "--out",
                               str(tmp_path / f"o{k}")], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True) for k in range(3)]
    for p in procs:
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
