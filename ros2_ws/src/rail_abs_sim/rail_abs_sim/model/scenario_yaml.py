"""The YAML side of scenario files: bounded UTF-8 reading, a strict loader and its dumper.

The loader is yaml.SafeLoader with two changes: a key repeated in one mapping is refused (PyYAML
keeps the last one silently), and a plain scalar such as 3.0e5 or 1e-3, a float in YAML 1.2 but a
string under PyYAML's YAML 1.1 rules, reads as a float. The dumper quotes any string that this
loader would read as something else, so that a dumped document reads back as it was.
"""

from __future__ import annotations

import io
import re
import stat
from pathlib import Path
from typing import Any

import yaml

from rail_abs_sim.model.errors import ScenarioError, bounded_repr

# largest scenario file read (bytes): 1 MiB, which PyYAML's pure-Python loader parses in 1-10 s
MAX_SCENARIO_BYTES = 1 << 20
FILE = "<file>"  # the ScenarioError field of errors about the file as a whole
MERGE_TAG = "tag:yaml.org,2002:merge"
FLOAT_TAG = "tag:yaml.org,2002:float"
# a float with an exponent but no '.' or no exponent sign, which YAML 1.1's float pattern misses
EXPONENT_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$")
FLOAT_FIRST_CHARACTERS = list("-+.0123456789")


MAX_ALIASES = 1000  # aliases (*name) in one document
MAX_EXPANDED_NODES = 1_000_000  # nodes of a document with every alias expanded: more than a
# MAX_SCENARIO_BYTES file holds without aliases, and far less than a "billion laughs" gives


class ScenarioLoader(yaml.SafeLoader):
    """SafeLoader refusing duplicate keys and reading 3.0e5 as a float (see the module text),
    and aliases beyond MAX_ALIASES or expanding past MAX_EXPANDED_NODES nodes (nested aliases
    of aliases: a few hundred bytes that expand to billions of values)."""

    def get_single_node(self) -> yaml.Node | None:
        node = super().get_single_node()
        if node is not None:
            self._check_aliases(node)
        return node

    def _check_aliases(self, root: yaml.Node) -> None:
        aliases = _alias_count(root)
        if aliases > MAX_ALIASES:
            allowed = f"at most {MAX_ALIASES} aliases (*name) in a document; it has {aliases}"
            raise ScenarioError(FILE, self.name, allowed)
        if _expanded_size(root, {}) > MAX_EXPANDED_NODES:
            allowed = f"a document of at most {MAX_EXPANDED_NODES} values with its aliases expanded"
            raise ScenarioError(FILE, self.name, allowed)

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            self._refuse_duplicates(node, deep)
        return super().construct_mapping(node, deep)

    def _refuse_duplicates(self, node: yaml.MappingNode, deep: bool) -> None:
        first_line: dict[Any, int] = {}
        for key_node, _ in node.value:
            if key_node.tag == MERGE_TAG:  # '<<' keys: later explicit keys override, by design
                continue
            key = self.construct_object(key_node, deep=deep)
            line = key_node.start_mark.line + 1
            try:
                seen = key in first_line
            except TypeError:  # an unhashable key: SafeConstructor refuses it with its mark
                continue
            if seen:
                raise ScenarioError(
                    FILE,
                    self.name,
                    f"each key once in a mapping; key {bounded_repr(key)} is at line "
                    f"{first_line[key]} and again at line {line}",
                )
            first_line[key] = line


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [part for pair in node.value for part in pair]
    return list(node.value) if isinstance(node, yaml.SequenceNode) else []


def _alias_count(root: yaml.Node) -> int:
    """Edges to a node reached before (an alias), each node's children walked once."""
    seen: set[int] = set()
    stack, aliases = [root], 0
    while stack:
        node = stack.pop()
        if id(node) in seen:
            aliases += 1
            continue
        seen.add(id(node))
        stack.extend(_children(node))
    return aliases


def _expanded_size(node: yaml.Node, sizes: dict[int, int]) -> int:
    """The nodes under node, itself included, with each alias counted as what it stands for;
    capped past MAX_EXPANDED_NODES."""
    if (known := sizes.get(id(node))) is not None:
        return known
    sizes[id(node)] = MAX_EXPANDED_NODES + 1  # a cycle (a recursive alias): too large
    total = 1
    for child in _children(node):
        total = min(total + _expanded_size(child, sizes), MAX_EXPANDED_NODES + 1)
    sizes[id(node)] = total
    return total


class ScenarioDumper(yaml.SafeDumper):
    """SafeDumper that quotes the strings ScenarioLoader would read as floats."""


for _cls in (ScenarioLoader, ScenarioDumper):
    _cls.add_implicit_resolver(FLOAT_TAG, EXPONENT_FLOAT, FLOAT_FIRST_CHARACTERS)


def read_text(path: Path) -> str:
    """The text of a scenario file: a file (not a folder) of at most MAX_SCENARIO_BYTES bytes of
    UTF-8. Reads at most MAX_SCENARIO_BYTES + 1 bytes, whatever the file claims to hold."""
    try:
        info = path.stat()
        if stat.S_ISDIR(info.st_mode):
            raise ScenarioError(FILE, str(path), "a scenario file, not a folder")
        _check_size(path, f"{info.st_size} bytes", info.st_size > MAX_SCENARIO_BYTES)
        with path.open("rb") as stream:
            raw = stream.read(MAX_SCENARIO_BYTES + 1)
    except OSError as err:
        raise ScenarioError(FILE, str(path), f"a readable YAML file ({err})") from err
    _check_size(path, f"more than {MAX_SCENARIO_BYTES} bytes", len(raw) > MAX_SCENARIO_BYTES)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ScenarioError(
            FILE,
            str(path),
            f"UTF-8 text; not UTF-8: byte 0x{raw[err.start]:02x} at byte offset {err.start}",
        ) from None


def _check_size(path: Path, size: str, too_large: bool) -> None:
    if too_large:
        raise ScenarioError(
            FILE,
            str(path),
            f"a file of at most {MAX_SCENARIO_BYTES} bytes (MAX_SCENARIO_BYTES); it has {size}",
        )


def parse(text: str, name: str) -> Any:
    """The one YAML document of text, read with ScenarioLoader; name goes into error marks."""
    stream = io.StringIO(text)
    stream.name = name  # what the marks of errors name
    try:
        return _load(stream)
    except yaml.YAMLError as err:
        raise ScenarioError(FILE, name, f"valid YAML ({err})") from err
    except RecursionError:  # nesting deeper than the parser's recursion allows
        raise ScenarioError(FILE, name, "valid YAML nested less deeply") from None


def _load(stream: io.StringIO) -> Any:
    loader = ScenarioLoader(stream)  # reads the first characters: may raise a ReaderError
    try:
        return loader.get_single_data()
    finally:
        loader.dispose()


def dump(document: Any) -> str:
    """document as YAML text, keys in the document's order; a mapping or list of scalars only
    (a segment, a driver step) in flow style on one line, as the shipped files have them."""
    return yaml.dump(
        document,
        Dumper=ScenarioDumper,
        sort_keys=False,
        default_flow_style=None,  # a collection of scalars on one line: {kind: curve, ...}
        allow_unicode=True,
        width=1 << 16,  # no line breaks inside a flow collection
    )
