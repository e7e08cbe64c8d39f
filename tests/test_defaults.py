"""Issue «defaults»: the first try on someone else's system (this file grows with the issue)."""

from __future__ import annotations

import numpy as np

from conftest import PAPER_TOML
from fuzzysmc.cli import main
from fuzzysmc.config import load_config

PLANT = """
[plant]
type = "equations"
states = ["th", "w"]
inputs = ["tau"]
params = {{ J = {J}, c = 0.1 }}
equations = {{ dth = "w", dw = "(-c*w + tau)/J - sin(th)" }}

[model]
source = "sdc"
premises = ["th"]
region = {{ th = [-1, 1] }}
[[model.rules]]
name = "low"
point = [0, 0]
memberships = [{{ type = "linear", params = [1, -1] }}]
[[model.rules]]
name = "high"
point = [1, 0]
memberships = [{{ type = "complement", rule = "low" }}]

[sweep]
parameters = {{ J = "0.2:0.2:1.0" }}
relaxations = ["tanaka-wang"]
target = "surface"
"""


def test_a_sweep_parameter_that_a_plant_parameter_would_shadow_is_refused(tmp_path, capsys):
    """Was: exit 0, "5 of 5 points", the same margin at every J, the model at J = 0.5."""
    cfg = tmp_path / "shadow.toml"
    cfg.write_text(PLANT.format(J="0.5"))
    code = main(["sweep", str(cfg), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "sweep.parameters.J" in err and 'write J = "J"' in err
    assert not (tmp_path / "out").exists()


def test_a_plant_parameter_written_as_the_sweep_name_is_swept(tmp_path):
    from fuzzysmc.config import sweep_model

    cfg = tmp_path / "swept.toml"
    cfg.write_text(PLANT.format(J='"J"'))
    raw = load_config(cfg).raw
    B = [sweep_model(raw, {"J": J}).B for J in (0.2, 0.4)]
    np.testing.assert_allclose(B[0], 2.0 * B[1])  # B = 1/J


def test_a_built_in_plant_can_sweep_its_parameters(tmp_path):
    """The built-in plants read the sweep's names too (they were shadowed by the field names)."""
    from fuzzysmc.config import sweep_model

    raw = load_config(PAPER_TOML).raw
    raw = {**raw, "plant": {**raw["plant"], "params": {**raw["plant"]["params"],
                                                       "m": "m_pend"}}}
    models = [sweep_model(raw, {"m_pend": v}) for v in (0.22, 0.5)]
    assert not np.allclose(models[0].B, models[1].B)
