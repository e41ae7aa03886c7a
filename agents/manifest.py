"""The shipped agents' manifest (``agents/pretrained/manifest.yml``): one entry per agent, with
the command and seed that produced it; read with limits (:mod:`agents.yaml_files`)."""

from __future__ import annotations

import pathlib

from .yaml_files import ConfigError, read_yaml_file

__all__ = ["PRETRAINED_DIR", "MAX_MANIFEST_BYTES", "load_manifest"]

PRETRAINED_DIR = pathlib.Path(__file__).parent / "pretrained"
#: Largest agent manifest [bytes] (the shipped one is about 5 kB).
MAX_MANIFEST_BYTES = 1024 * 1024


def load_manifest(directory: pathlib.Path = PRETRAINED_DIR) -> list[dict]:
    path = directory / "manifest.yml"
    if not path.is_file():
        return []
    entries = read_yaml_file(path, "agent manifest", max_bytes=MAX_MANIFEST_BYTES) or []
    if not isinstance(entries, list) or not all(isinstance(e, dict) and "file" in e for e in entries):
        raise ConfigError(f"{str(path)!r} must be a list of entries, each with a 'file'")
    for e in entries:
        e["path"] = str(directory / e["file"])
    return entries
