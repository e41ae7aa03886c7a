"""Every flexarm subcommand's --help: each option described, its default shown, plain text (issue 9)."""

import argparse
import importlib
import re

import pytest

SUBCOMMANDS = {  # the modules agents/cli.py dispatches to
    "compare": "agents.compare",
    "train": "agents.train",
    "evaluate": "agents.evaluate",
    "select": "agents.select",
    "sweep": "agents.sweep.cli",
    "ship": "agents.sweep.ship",
    "warmup": "flexarm_env.warmup",
}
RST = re.compile(r"``|:(mod|func|class|data|meth|attr|obj|exc):`")


class _Parser(Exception):
    def __init__(self, parser):
        super().__init__("captured")
        self.parser = parser


def parser_of(command: str, monkeypatch) -> argparse.ArgumentParser:
    """The argparse parser that ``flexarm <command>`` builds, captured in-process when it parses."""

    def capture(self, args=None, namespace=None):
        raise _Parser(self)

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", capture)
    main = importlib.import_module(SUBCOMMANDS[command]).main
    with pytest.raises(_Parser) as got:
        main(["--help"])
    return got.value.parser


def test_the_list_covers_every_subcommand():
    from agents.cli import USAGE

    listed = re.search(r"\{([a-z,]+)\}", USAGE).group(1).split(",")
    assert sorted(listed) == sorted(SUBCOMMANDS)


def _options(parser):
    for action in parser._actions:
        if not isinstance(action, argparse._HelpAction):
            yield "/".join(action.option_strings) or action.dest, action


@pytest.mark.parametrize("command", list(SUBCOMMANDS))
def test_help_describes_every_option_in_plain_text(command, monkeypatch):
    parser = parser_of(command, monkeypatch)
    text = parser.format_help()
    found = [m.group(0) for m in RST.finditer(text)]
    assert not found, f"RST markup in 'flexarm {command} --help': {found}"
    for name, action in _options(parser):
        assert action.help and action.help.strip() and action.help is not argparse.SUPPRESS, \
            f"flexarm {command} {name} has no help"
        assert not RST.search(action.help), f"flexarm {command} {name}: RST markup in {action.help!r}"


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_help_shows_every_default(command, monkeypatch):
    parser = parser_of(command, monkeypatch)
    shows_defaults = issubclass(parser.formatter_class, argparse.ArgumentDefaultsHelpFormatter)
    for name, action in _options(parser):
        if action.default is not None and action.default is not argparse.SUPPRESS:
            assert shows_defaults or "%(default)" in action.help or "default" in action.help, \
                f"flexarm {command} {name} does not show its default {action.default!r}: {action.help!r}"


def test_ship_prefix_and_rule_are_described(monkeypatch):
    parser = parser_of("ship", monkeypatch)
    actions = {a.dest: a for a in parser._actions}
    assert "suffix" not in actions["prefix"].help and "_NAME.zip" in actions["prefix"].help
    assert actions["rule"].help and "(default: %(default)s)" in actions["rule"].help
    assert "(default: median-return)" in " ".join(parser.format_help().split())


def test_rst_is_taken_out_of_help_text():
    from agents.text import plain_text

    assert plain_text("the ``nominal`` case, :mod:`controllers.metrics`, :func:`~a.b`") == \
        "the nominal case, controllers.metrics, a.b"


def test_the_cli_subprocess_tests_are_marked_slow():
    from tests.agents import test_training

    for test in (test_training.test_bad_input_gives_a_message_and_no_traceback,
                 test_training.test_select_ranks_checkpoints_by_the_bar):
        assert "slow" in [m.name for m in getattr(test, "pytestmark", [])], test.__name__
