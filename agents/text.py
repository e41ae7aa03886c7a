"""Text helpers every command shares: plurals and docstrings as plain text for ``--help``."""

from __future__ import annotations

import re

__all__ = ["plural", "plain_text"]


def plural(n: int, word: str, words: str | None = None) -> str:
    """``1 figure``, ``2 figures``; ``words`` for irregular plurals (``policies``)."""
    return f"{n} {word if n == 1 else (words or word + 's')}"


_RST_ROLE = re.compile(r":(?:mod|func|class|data|meth|attr|obj|exc):`~?([^`]+)`")
_RST_LITERAL = re.compile(r"``([^`]+)``")


def plain_text(text: str) -> str:
    """A reStructuredText docstring as plain text for ``--help``: ``x`` and :mod:`x` become x."""
    return _RST_LITERAL.sub(r"\1", _RST_ROLE.sub(r"\1", text))
