"""flexarm ship hardening: a sweep folder is untrusted input. Names that build paths or card
lines are plain or refused, nothing is written outside --out, the card escapes what it quotes,
non-finite returns are refused, symlinks do not lead out of the sweep folder, an oversize family
leaves nothing half-written, and bad input is one line with exit status 2."""

import json
import math
import os
import pathlib

import pytest
import yaml

from agents.config import ConfigError
from agents.sweep import ship as ship_module
from agents.sweep.ship import main, ship


def quiet(*args):
    pass


@pytest.fixture(autouse=True)
def fake_export(monkeypatch):
    """Exporting a model (loading and saving SB3 zips) is not what these tests are about: a file
    of the size given in the run's ``fake_size.txt`` (default 1 kB) stands in for it."""
    def export(algo, source, destination):
        size_file = pathlib.Path(source).parent / "fake_size.txt"
        size = int(size_file.read_text()) if size_file.is_file() else 1000
        pathlib.Path(destination).write_bytes(b"z" * size)
        return size

    monkeypatch.setattr(ship_module, "export_for_shipping", export)


def make_run(sweep, name, configuration, seed, ret=-1.0, algo="sac", env_id="FlexArm-v0", rows=None, host="vm",
             size=None):
    run = sweep / "runs" / name
    run.mkdir(parents=True)
    (run / "config.yml").write_text(yaml.safe_dump({"algo": algo, "env_id": env_id, "env_kwargs": {},
                                                    "hyperparams": {"batch_size": 16}, "seed": seed}))
    (run / "model.zip").write_bytes(b"PK")
    if size is not None:
        (run / "fake_size.txt").write_text(str(size))
    rows = rows if rows is not None else [{"case": "nominal", "variant": "90 deg, 0.1 kg", "settling_time": 1.0,
                                           "peak_tip_deflection": 0.05, "episode_return": ret}]
    result = {"spec": {"name": name, "configuration": configuration, "seed": seed, "algo": algo, "env_id": env_id},
              "metrics": {"return": ret, "settling_time": 1.0, "peak_tip_deflection": 0.05},
              "rows": rows, "timesteps": 100, "train_wall_time_s": 1.5, "evaluated": "final", "host": host}
    (run / "sweep_result.json").write_text(json.dumps(result))
    return run


def make_sweep(tmp_path, name="fam", families=(("sac scratch", "sac"),), seeds=(0, 1, 2)):
    sweep = tmp_path / "sweep"
    (sweep / "runs").mkdir(parents=True)
    (sweep / "sweep.yml").write_text(yaml.safe_dump({"config": {"name": name, "eval_freq": 100}, "sessions": []}))
    for configuration, algo in families:
        for seed in seeds:
            make_run(sweep, f"{configuration.replace(' ', '_')}_s{seed}", configuration, seed, -1.0 - seed, algo)
    return sweep


def files_under(path):
    return sorted(str(p.relative_to(path)) for p in path.rglob("*"))


def test_a_plain_sweep_still_ships(tmp_path):
    sweep = make_sweep(tmp_path)
    out = tmp_path / "out"
    (entry,) = ship(sweep, out, printer=quiet)
    assert entry["file"] == "sac_scratch_fam.zip" and entry["seed"] == 1
    assert files_under(out) == ["manifest.yml", "sac_scratch_fam.md", "sac_scratch_fam.zip"]


@pytest.mark.parametrize("configuration", ["./../escaped", "../../escaped", "a/b", "a\\b", "..", ".hidden",
                                           "sac\nscratch", "sac\x1b[31m", "sac <b>x</b>", "sac [x](http://e.x)",
                                           "sac `x`", "sac | x", "sac *x*", "", " sac"])
def test_a_configuration_name_that_is_not_plain_is_refused_and_nothing_leaves_out(tmp_path, configuration):
    sweep = tmp_path / "sweep"
    (sweep / "runs").mkdir(parents=True)
    (sweep / "sweep.yml").write_text(yaml.safe_dump({"config": {"name": "fam"}}))
    make_run(sweep, "sac_s0", configuration, 0)
    out = tmp_path / "a" / "b" / "out"
    before = files_under(tmp_path)
    with pytest.raises(ConfigError) as e:
        ship(sweep, out, printer=quiet)
    assert repr(configuration) in str(e.value) and "configuration" in str(e.value)
    assert "\n" not in str(e.value)
    after = [f for f in files_under(tmp_path) if not f.startswith("a/b/out") and f not in ("a", "a/b")]
    assert after == [f for f in before], "ship wrote outside --out"
    assert not out.exists() or files_under(out) == []


@pytest.mark.parametrize("where, bad", [("prefix", "../up"), ("prefix", "x/y"), ("prefix", "a\nb"),
                                        ("sweep name", "../../up"), ("sweep name", "x<y>"), ("sweep name", ["x"]),
                                        ("algo", "../sac"), ("env_id", "FlexArm-v0\n# pwned"),
                                        ("run name", "sac\nrun")])
def test_every_name_from_the_sweep_folder_is_checked(tmp_path, where, bad):
    sweep = make_sweep(tmp_path, seeds=(0,))
    prefix = None
    if where == "prefix":
        prefix = bad
    elif where == "sweep name":
        (sweep / "sweep.yml").write_text(yaml.safe_dump({"config": {"name": bad}}))
    elif where == "algo":
        (sweep / "runs" / "sac_scratch_s0" / "config.yml").write_text(yaml.safe_dump({"algo": bad,
                                                                                      "env_id": "FlexArm-v0"}))
    elif where == "env_id":
        (sweep / "runs" / "sac_scratch_s0" / "config.yml").write_text(yaml.safe_dump({"algo": "sac",
                                                                                      "env_id": bad}))
    else:
        make_run(sweep, bad, "sac other", 0)
    out = tmp_path / "out"
    with pytest.raises(ConfigError) as e:
        ship(sweep, out, prefix=prefix, printer=quiet)
    assert repr(bad) in str(e.value) or str(bad) in str(e.value), str(e.value)
    assert not out.exists() or files_under(out) == []


def test_the_model_card_escapes_what_it_quotes(tmp_path):
    sweep = make_sweep(tmp_path, seeds=(0,))
    rows = [{"case": "nominal", "variant": "<img src=x onerror=alert(1)> | [link](http://e.x)",
             "settling_time": 1.0, "peak_tip_deflection": 0.05, "episode_return": -1.0}]
    run = sweep / "runs" / "sac_scratch_s0"
    result = json.loads((run / "sweep_result.json").read_text())
    result.update(rows=rows, host="h`ost\n# Title <script>")
    (run / "sweep_result.json").write_text(json.dumps(result))
    (run / "config.yml").write_text(yaml.safe_dump({"algo": "sac", "env_id": "FlexArm-v0",
                                                    "env_kwargs": {"note": "```\n# out of the fence"},
                                                    "hyperparams": {}}))
    out = tmp_path / "out"
    ship(sweep, out, printer=quiet)
    card = (out / "sac_scratch_fam.md").read_text()
    assert "<img" not in card and "<script>" not in card and "[link](" not in card
    assert "&lt;img" in card
    assert not any(line.startswith("# Title") for line in card.splitlines())
    table = [line for line in card.splitlines() if line.startswith("| nominal")]
    assert len(table) == 1 and table[0].count(" | ") == 6  # the variant's '|' does not add a column
    # the env kwargs' string does not close the code block: the fence is longer than any run of backticks in it
    assert "````yaml" in card


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_non_finite_return_is_refused(tmp_path, value):
    sweep = make_sweep(tmp_path)
    path = sweep / "runs" / "sac_scratch_s1" / "sweep_result.json"
    result = json.loads(path.read_text())
    result["metrics"]["return"] = value
    path.write_text(json.dumps(result))
    out = tmp_path / "out"
    with pytest.raises(ConfigError, match="return .*not a finite number") as e:
        ship(sweep, out, printer=quiet)
    assert "sac_scratch_s1" in str(e.value)
    assert not out.exists() or files_under(out) == []


def test_symlinks_do_not_lead_out_of_the_sweep_folder(tmp_path):
    sweep = make_sweep(tmp_path, seeds=(0,))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    outside = make_run(elsewhere, "sac_other_s0", "sac other", 0)  # elsewhere/runs/sac_other_s0
    os.symlink(outside, sweep / "runs" / "sac_other_s0")
    out = tmp_path / "out"
    with pytest.raises(ConfigError, match="symlink|outside the sweep folder") as e:
        ship(sweep, out, printer=quiet)
    assert "sac_other_s0" in str(e.value)
    assert not out.exists() or files_under(out) == []
    # a model file linked from elsewhere is refused as well
    os.unlink(sweep / "runs" / "sac_other_s0")
    model = sweep / "runs" / "sac_scratch_s0" / "model.zip"
    model.unlink()
    os.symlink(outside / "model.zip", model)
    with pytest.raises(ConfigError, match="symlink|outside the sweep folder"):
        ship(sweep, out, printer=quiet)
    assert not out.exists() or files_under(out) == []
    # and the runs folder itself
    model.unlink()
    (outside / "model.zip").rename(model)
    os.rename(sweep / "runs", tmp_path / "runs_moved")
    os.symlink(tmp_path / "runs_moved", sweep / "runs")
    with pytest.raises(ConfigError, match="symlink|outside the sweep folder"):
        ship(sweep, out, printer=quiet)


def test_an_oversize_family_leaves_nothing_half_written(tmp_path):
    sweep = make_sweep(tmp_path, families=(("sac scratch", "sac"), ("td3 scratch", "td3")), seeds=(0,))
    (sweep / "runs" / "td3_scratch_s0" / "fake_size.txt").write_text(str(ship_module.MAX_SIZE + 1))
    out = tmp_path / "out"
    out.mkdir()
    (out / "manifest.yml").write_text("# shipped\n- name: old\n  file: old.zip\n")
    (out / "old.zip").write_bytes(b"old")
    before = {p: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(ConfigError, match="MB"):
        ship(sweep, out, printer=quiet)
    assert {p: p.read_bytes() for p in out.iterdir()} == before  # not the first family's files, no temp files
    assert list(out.glob(".*")) == []


def test_too_many_members_or_families_are_refused_before_anything_is_written(tmp_path, monkeypatch):
    monkeypatch.setattr(ship_module, "MAX_MEMBERS", 2)
    sweep = make_sweep(tmp_path, seeds=(0, 1, 2))
    out = tmp_path / "out"
    with pytest.raises(ConfigError, match=r"3 runs.*at most 2"):
        ship(sweep, out, printer=quiet)
    assert not out.exists() or files_under(out) == []


@pytest.mark.parametrize("damage", ["binary sweep.yml", "list sweep.yml", "config not a mapping", "name a list",
                                    "run config not yaml", "run config missing", "run config a list",
                                    "configuration a list", "seed a string", "rows not a list", "row not a mapping",
                                    "metrics missing", "deep json", "host a mapping"])
def test_a_malformed_sweep_folder_is_one_line_and_exit_2(tmp_path, capsys, damage):
    sweep = make_sweep(tmp_path, seeds=(0,))
    run = sweep / "runs" / "sac_scratch_s0"
    result = json.loads((run / "sweep_result.json").read_text())
    if damage == "binary sweep.yml":
        (sweep / "sweep.yml").write_bytes(b"\x00\xff\xfe binary")
    elif damage == "list sweep.yml":
        (sweep / "sweep.yml").write_text("[1, 2]\n")
    elif damage == "config not a mapping":
        (sweep / "sweep.yml").write_text("config: [1, 2]\n")
    elif damage == "name a list":
        (sweep / "sweep.yml").write_text("config: {name: [1, 2]}\n")
    elif damage == "run config not yaml":
        (run / "config.yml").write_text("algo: [unclosed\n")
    elif damage == "run config missing":
        (run / "config.yml").unlink()
    elif damage == "run config a list":
        (run / "config.yml").write_text("- sac\n")
    elif damage == "deep json":
        (run / "sweep_result.json").write_text("[" * 100000 + "]" * 100000)
    else:
        if damage == "configuration a list":
            result["spec"]["configuration"] = ["sac", "scratch"]
        elif damage == "seed a string":
            result["spec"]["seed"] = "zero"
        elif damage == "rows not a list":
            result["rows"] = "rows"
        elif damage == "row not a mapping":
            result["rows"] = [1]
        elif damage == "metrics missing":
            del result["metrics"]["settling_time"]
        elif damage == "host a mapping":
            result["host"] = {"a": 1}
        (run / "sweep_result.json").write_text(json.dumps(result))
    out = tmp_path / "out"
    assert main([str(sweep), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert err.startswith("flexarm ship: ")
    assert not out.exists() or files_under(out) == []


def test_a_bad_out_is_one_line_and_exit_2(tmp_path, capsys):
    sweep = make_sweep(tmp_path, seeds=(0,))
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    for out in (a_file, a_file / "below"):
        assert main([str(sweep), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
        assert "--out" in err and str(out) in err
    if os.geteuid() != 0:  # root writes anywhere
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        assert main([str(sweep), "--out", str(locked)]) == 2
        assert "--out" in capsys.readouterr().err
    assert a_file.read_text() == "x"
    # a malformed manifest already in --out: one line too
    out = tmp_path / "out"
    out.mkdir()
    (out / "manifest.yml").write_text("- {name: x}\n")
    assert main([str(sweep), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert sorted(p.name for p in out.iterdir()) == ["manifest.yml"]
