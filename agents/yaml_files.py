"""YAML from files a user hands over (configs, hyperparameters, manifests): plain data, with limits.

Every YAML file flexarm reads is untrusted input. It is read with :class:`YamlLoader`,
PyYAML's safe loader (plain data only: no tag constructs an object) with YAML 1.2's floats:
``3e-4`` and ``1E5`` are numbers (YAML 1.1, PyYAML's default, wants ``3.0e-4`` and reads
``3e-4`` as a string). Before anything is built, :func:`check_yaml_shape` walks the event
stream and refuses a document nested more than :data:`MAX_DEPTH` deep, holding more than
:data:`MAX_NODES` values once its aliases are expanded (an alias bomb), or with an alias
inside its own anchor; :func:`read_yaml_file` also caps the file's size. Every problem is one
:class:`ConfigError` line naming the file.
"""

from __future__ import annotations

import pathlib
import re

import yaml

__all__ = ["ConfigError", "YamlLoader", "load_yaml", "yaml_problem", "check_yaml_shape", "load_plain_yaml",
           "read_yaml_file", "MAX_CONFIG_BYTES", "MAX_DEPTH", "MAX_NODES"]

#: Reading a config file: its size [bytes] (the shipped ones are 1-3 kB), how deep its mappings
#: and lists nest, and how many values it holds once its YAML aliases are expanded.
MAX_CONFIG_BYTES = 64 * 1024
MAX_DEPTH = 32
MAX_NODES = 100_000


class ConfigError(ValueError):
    """A hyperparameter file or command-line setting that cannot be used."""


class YamlLoader(yaml.SafeLoader):
    """PyYAML's :class:`yaml.SafeLoader` (plain data only, no object is constructed from a tag)
    whose floats are YAML 1.2's: ``1e-3``, ``3e-4``, ``1E5``, ``-2.5e-3``, ``1.0e5``, ``.5``,
    ``.inf``, ``-.inf``, ``.nan`` (YAML 1.1 reads the first four as strings)."""


YamlLoader.add_implicit_resolver(  # the float regex of YAML 1.2's core schema, plus 1.1's 1_000.5 and base 60
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                   |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                   |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                   |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+\.[0-9_]*
                   |[-+]?\.(?:inf|Inf|INF)
                   |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def load_yaml(text: str):
    """The YAML document ``text``, read by :class:`YamlLoader` (safe, YAML 1.2 floats)."""
    return yaml.load(text, Loader=YamlLoader)  # a SafeLoader: plain data only


def yaml_problem(e) -> str:
    """A YAML error in one line: the problem and where."""
    mark = getattr(e, "problem_mark", None)
    problem = getattr(e, "problem", None) or (str(e).splitlines() or [type(e).__name__])[0]
    return problem + (f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else "")


def check_yaml_shape(text: str, where: str, max_depth: int = MAX_DEPTH, max_nodes: int = MAX_NODES) -> None:
    """Refuse, from YAML's event stream (before anything is built), a document nested more than
    ``max_depth`` deep, holding more than ``max_nodes`` values once its aliases are expanded, or
    with an alias inside its own anchor (a recursive structure)."""
    stack = []  # [values so far, anchor] of each open mapping or list
    sizes: dict = {}  # anchor -> the values an alias to it stands for
    total = 0

    def add(n: int) -> None:
        nonlocal total
        if stack:
            stack[-1][0] += n
            count = stack[-1][0]
        else:
            total += n
            count = total
        if count > max_nodes:
            raise ConfigError(f"{where}: its YAML aliases expand to more than {max_nodes} values (an alias bomb?); "
                              "write the values out")

    try:
        for event in yaml.parse(text, Loader=YamlLoader):
            if isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
                if len(stack) >= max_depth:
                    raise ConfigError(f"{where}: mappings and lists nested more than {max_depth} deep")
                stack.append([1, event.anchor])
            elif isinstance(event, yaml.CollectionEndEvent):
                n, anchor = stack.pop()
                if anchor is not None:
                    sizes[anchor] = n
                add(n)
            elif isinstance(event, yaml.ScalarEvent):
                if event.anchor is not None:
                    sizes[event.anchor] = 1
                add(1)
            elif isinstance(event, yaml.AliasEvent):
                if any(anchor == event.anchor for _, anchor in stack):
                    raise ConfigError(f"{where}: the YAML alias *{event.anchor} is inside its own anchor (a recursive "
                                      "structure)")
                add(sizes.get(event.anchor, 1))
    except yaml.YAMLError as e:
        raise ConfigError(f"malformed YAML in {where}: {yaml_problem(e)}") from None


def load_plain_yaml(text: str, where: str, max_depth: int = MAX_DEPTH, max_nodes: int = MAX_NODES):
    """The YAML document ``text`` (:func:`load_yaml`: safe, YAML 1.2 floats) once
    :func:`check_yaml_shape` passed; any problem is a one-line :class:`ConfigError` naming ``where``."""
    check_yaml_shape(text, where, max_depth, max_nodes)
    try:
        return load_yaml(text)
    except yaml.YAMLError as e:
        raise ConfigError(f"malformed YAML in {where}: {yaml_problem(e)}") from None
    except RecursionError:  # not reached after check_yaml_shape; kept as the last guard
        raise ConfigError(f"{where}: mappings and lists nested too deep") from None


def read_yaml_file(path, kind: str, max_bytes: int = MAX_CONFIG_BYTES, **limits):
    """The YAML document in ``path``, read with limits (its size, then :func:`load_plain_yaml`);
    a missing, unreadable, oversize, binary or malformed file is a one-line :class:`ConfigError`."""
    path = pathlib.Path(path)
    where = f"{kind} {str(path)!r}"
    try:
        if not path.is_file():
            raise ConfigError(f"{where} not found")
        size = path.stat().st_size
        if size > max_bytes:
            raise ConfigError(f"{where} is {size} bytes: more than the {max_bytes} bytes a {kind} may have")
        with open(path, "rb") as fh:
            data = fh.read(max_bytes + 1)
        if len(data) > max_bytes:
            raise ConfigError(f"{where} is more than the {max_bytes} bytes a {kind} may have")
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{where} is not UTF-8 text (a binary file?)") from None
    except OSError as e:
        raise ConfigError(f"{where} cannot be read: {e.strerror or e}") from None
    return load_plain_yaml(text, where, **limits)
