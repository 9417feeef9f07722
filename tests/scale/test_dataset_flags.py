"""`rigid dataset`'s ablation and protocol flags: bad values are refused before anything is written."""

from __future__ import annotations

import pytest

from graspsmith.cli.main import main


@pytest.mark.parametrize("flag, value, shown", [
    ("--energy", "nope", "'nope'"),
    ("--protocols", "graspqp,foo", "'graspqp,foo'"),
    ("--protocols", "graspqp,graspqp", "'graspqp,graspqp'"),
    ("--optimizer", "adam", "'adam'"),
])
def test_bad_flag_refused_nothing_written(tmp_path, capsys, flag, value, shown):
    out = tmp_path / "ds"
    objects = tmp_path / "objects.txt"
    objects.write_text("primitive:sphere\n")
    try:
        rc = main(["rigid", "dataset", "--objects", str(objects), "--hands", "allegro",
                   flag, value, "--out", str(out)])
    except SystemExit as exc:  # argparse's choices
        rc = exc.code
    assert rc == 2
    assert shown in capsys.readouterr().err
    assert not out.exists()


def test_energy_names():
    from graspsmith.cli.inputs import force_closure_cfg
    from graspsmith.rigid.energy.force_closure_cfg import ForceClosureCfg

    assert force_closure_cfg("dexgraspnet") == ForceClosureCfg.dexgraspnet()
    assert force_closure_cfg("graspqp") == ForceClosureCfg.reference()
    assert force_closure_cfg("tdg") != force_closure_cfg("graspqp")
