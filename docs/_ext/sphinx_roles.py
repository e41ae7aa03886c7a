"""A Griffe extension for the API pages: the docstrings' Sphinx roles in Markdown.

flexarm's docstrings are numpy style with Sphinx roles (``:class:`~flexarm_env.model.ArmParameters```,
``:func:`simulate```, ``:math:`q_f```). mkdocstrings renders Markdown, where a role would show as
``:class:`` followed by code. This extension rewrites, in every docstring, before it is parsed:

* ``:class:`, :func:`, :meth:`, :mod:`, :data:`, :attr:`, :exc:`, :obj:`, :const:``: an optional
  cross-reference (mkdocs-autorefs' ``<autoref optional ...>``): a link where the site documents the
  object, plain code where it does not (no warning either way). ``~a.b.C`` shows ``C``; a name
  without dots is looked up in the docstring's class, then in its module; one starting with a dot
  is taken relative to the docstring's package;
* ``:math:`x``` to ``\\(x\\)``, which ``pymdownx.arithmatex`` (generic mode) renders;
* any other role (``:ref:``, ``:doc:`` ...) to plain code.

Loaded by mkdocstrings from mkdocs.yml (``extensions: [docs/_ext/sphinx_roles.py:SphinxRoles]``).
"""

from __future__ import annotations

import html
import re

import griffe

ROLE = re.compile(r":(?:py:)?(?P<role>[a-z]+):`(?P<body>[^`]+)`")
OBJECT_ROLES = {"class", "func", "meth", "mod", "data", "attr", "exc", "obj", "const", "type"}


def _module_path(obj: griffe.Object) -> str:
    module = obj if obj.is_module else obj.module
    return module.path


def _identifiers(target: str, obj: griffe.Object) -> tuple[str, str | None]:
    """The identifier to link ``target`` to, and a second one autorefs tries if the first is unknown."""
    if target.startswith("."):  # relative to the docstring's package: .slew, ..model
        module = _module_path(obj).split(".")
        package = module if obj.is_module and getattr(obj, "is_package", False) else module[:-1]
        level = len(target) - len(target.lstrip("."))
        base = package[: len(package) - (level - 1)] if level > 1 else package
        return ".".join([*base, target.lstrip(".")]), None
    if "." not in target:  # a member of the docstring's class, else a name of its module
        module = f"{_module_path(obj)}.{target}"
        cls = obj if obj.is_class else (obj.parent if obj.parent is not None and obj.parent.is_class else None)
        return (f"{cls.path}.{target}", module) if cls is not None else (module, None)
    return target, None


def rewrite(text: str, obj: griffe.Object) -> str:
    def replace(match: re.Match) -> str:
        role, body = match["role"], match["body"].strip()
        if role == "math":
            return f"\\({body}\\)"
        if role not in OBJECT_ROLES:
            return f"`{body}`"
        title_override = None
        if "<" in body and body.endswith(">"):  # :class:`title <target>`
            title_override, body = body[: body.index("<")].strip(), body[body.index("<") + 1 : -1].strip()
        short = body.startswith("~")
        target = body.lstrip("~").rstrip("()")
        title = title_override or (target.rsplit(".", 1)[-1] if short else target.lstrip("."))
        if role in {"func", "meth"} and not title_override:
            title += "()"
        identifier, fallback = _identifiers(target, obj)
        slug = f' slug="{html.escape(fallback)}"' if fallback else ""
        return (f'<autoref identifier="{html.escape(identifier)}"{slug} optional>'
                f"<code>{html.escape(title)}</code></autoref>")

    return ROLE.sub(replace, text)


class SphinxRoles(griffe.Extension):
    """Rewrite Sphinx roles in every docstring of the loaded packages."""

    def on_object(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.is_alias or obj.docstring is None:
            return
        obj.docstring.value = rewrite(obj.docstring.value, obj)
