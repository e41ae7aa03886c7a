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
