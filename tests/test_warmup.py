"""``flexarm warmup``: lists its targets, runs one, rejects an unknown one."""

import pytest

from flexarm_env.warmup import DEFAULT_TARGETS, TARGETS, main


def test_warmup_lists_its_targets(capsys):
    assert main(["--list"]) == 0
    names = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert names == list(TARGETS)
    assert set(DEFAULT_TARGETS) < set(TARGETS)


def test_warmup_runs_a_target_and_says_what_it_did(capsys):
    assert main(["simulate"]) == 0
    out = capsys.readouterr().out
    line = next(line for line in out.splitlines() if line.strip().startswith("simulate"))
    assert " s  compiled " in line and ", loaded " in line
    assert "done in" in out


def test_warmup_rejects_an_unknown_target(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["no-such-target"])
    assert exit_info.value.code == 2
    assert "no-such-target" in capsys.readouterr().err


def test_the_targets_split_into_groups_of_about_equal_compile_time():
    from flexarm_env.warmup import COLD_SECONDS, split_targets

    groups = split_targets(list(DEFAULT_TARGETS), 2)
    assert sorted(n for g in groups for n in g) == sorted(DEFAULT_TARGETS) and len(groups) == 2
    loads = [sum(COLD_SECONDS[n] for n in g) for g in groups]
    assert max(loads) - min(loads) <= max(COLD_SECONDS[n] for n in DEFAULT_TARGETS)
    assert split_targets(["simulate"], 4) == [["simulate"]]
    assert set(TARGETS) == set(COLD_SECONDS)


def test_warmup_in_two_processes_runs_every_target_once(capfd):
    assert main(["--jobs", "2", "simulate", "model"]) == 0
    out = capfd.readouterr().out
    assert "2 processes: " in out
    assert sum(line.strip().startswith(("simulate", "model")) for line in out.splitlines()) == 2
    with pytest.raises(SystemExit) as exit_info:
        main(["--jobs", "0"])
    assert exit_info.value.code == 2
