"""YAML files read with bounds, so a hostile file is refused in milliseconds, not minutes.

A YAML alias is a pointer: nine levels of nine aliases parse into a small graph that expands to
387 million strings once anything walks it (str(), repr(), a validation loop). Every reader of
a user's YAML (scene files, --config, the node's config_file, a rosbag2 metadata.yaml) goes
through `load_yaml_file`, which bounds, before any Python value is built:
- the file's size (MAX_FILE_BYTES; a scene is a few kB), read without trusting stat (a FIFO);
- the nesting depth (MAX_DEPTH; the composer recurses, so this also rules out RecursionError);
- the number of aliases (MAX_ALIASES) and the size of the document with every alias expanded
  (MAX_EXPANDED, in characters plus one per node), which is what a consumer would walk;
- recursive aliases (`&a [*a]`), which have no finite expansion.
"""
from __future__ import annotations

from pathlib import Path

import yaml

MAX_FILE_BYTES = 64 * 1024
MAX_DEPTH = 32
MAX_ALIASES = 64
MAX_EXPANDED = 4 * MAX_FILE_BYTES


class YamlRefused(ValueError):
    """A YAML file was refused; the message names the file and the reason."""


# libyaml's parser when present (some 20x faster than the pure-Python one)
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def check_events(text: str):
    """Nesting depth and alias count from the event stream, before any node is composed
    (composing recurses once per level)."""
    depth = aliases = 0
    for event in yaml.parse(text, Loader=_LOADER):
        if isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            depth += 1
            if depth > MAX_DEPTH:
                raise YamlRefused(f"nested deeper than {MAX_DEPTH} levels")
        elif isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            depth -= 1
        elif isinstance(event, yaml.AliasEvent):
            aliases += 1
            if aliases > MAX_ALIASES:
                raise YamlRefused(f"more than {MAX_ALIASES} aliases (*name)")


def expanded_size(node) -> int:
    """Characters plus nodes of the document with every alias written out; stops counting at
    MAX_EXPANDED (shared nodes are sized once, so this is linear in the graph)."""
    sizes = {}
    active = set()

    def size(n) -> int:
        key = id(n)
        if key in sizes:
            return sizes[key]
        if key in active:
            raise YamlRefused("an alias refers to a node that contains it (recursive)")
        active.add(key)
        if isinstance(n, yaml.ScalarNode):
            total = 1 + len(n.value)
        elif isinstance(n, yaml.SequenceNode):
            total = 1 + sum(size(child) for child in n.value)
        else:
            total = 1 + sum(size(k) + size(v) for k, v in n.value)
        active.discard(key)
        sizes[key] = total = min(total, MAX_EXPANDED + 1)
        return total

    return size(node)


def load_yaml_text(text: str):
    """Parse one YAML document within the bounds; YamlRefused (or yaml.YAMLError) if not."""
    check_events(text)
    loader = _LOADER(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        if expanded_size(node) > MAX_EXPANDED:
            raise YamlRefused(f"expands to more than {MAX_EXPANDED} characters through its "
                              f"aliases (a YAML 'alias bomb'?)")
        return loader.construct_document(node)
    finally:
        loader.dispose()


def load_yaml_file(path, label: str):
    """The parsed content of a YAML file; YamlRefused "<label> 'path': reason" otherwise."""
    where = f"{label} {str(path)!r}"
    try:
        with open(Path(path), "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise YamlRefused(f"{where}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise YamlRefused(f"{where}: larger than {MAX_FILE_BYTES // 1024} KiB; not read")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise YamlRefused(f"{where}: not UTF-8 text ({exc.reason} at byte {exc.start})") \
            from None
    try:
        return load_yaml_text(text)
    except YamlRefused as exc:
        raise YamlRefused(f"{where}: refused: {exc}") from None
    except yaml.YAMLError as exc:
        raise YamlRefused(f"{where}: not valid YAML: {exc}") from None
