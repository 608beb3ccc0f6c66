"""YAML loading that keeps line numbers: mappings and lists remember where each entry is.

PyYAML's composer gives every node a start mark; we build plain dicts/lists from the nodes
(subclasses carrying `.line` and per-key/per-item lines) so that validation can point at
the offending line. Duplicate keys, which PyYAML would silently overwrite, are errors.
"""
from __future__ import annotations

import yaml

from .errors import ScenarioError


class MDict(dict):
    """A mapping with `.line` (its own) and `.lines[key]` (line of each key)."""
    line = 0

    def line_of(self, key) -> int:
        return self.lines.get(key, self.line)


class MList(list):
    """A list with `.line` and `.lines[i]` (line of each item)."""
    line = 0

    def line_of(self, i) -> int:
        return self.lines[i] if 0 <= i < len(self.lines) else self.line


def load_yaml(text: str, file: str, empty: bool = False):
    """Parse `text` into MDict/MList (each knowing its lines); YAML syntax errors become
    ScenarioError at the reported line. An empty document is an error unless `empty`
    (then None). Every YAML file cosim reads goes through here: scenarios, sweep and figure
    files, regression tolerances and controller designs."""
    # libyaml's loader when present (about 20x faster); same nodes and marks
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)(text)
    try:
        node = loader.get_single_node()
        if node is None:
            if empty:
                return None
            raise ScenarioError(file, 1, "the file is empty; a scenario is a mapping with "
                                "name, stop_time, components, ...")
        return _Builder(loader, file).build(node)
    except RecursionError:
        raise ScenarioError(file, 0, "the YAML is nested too deeply (a scenario needs a few "
                            "levels)") from None
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        line = mark.line + 1 if mark else 0
        msg = f"YAML syntax error: {e.problem or e.context}"
        src = text.splitlines()[line - 1] if 0 < line <= len(text.splitlines()) else ""
        if "[" in src and "{" in src:
            msg += ("; inside { } a name with [ ] must be quoted, e.g. {signal: \"ctrl.u[1]\"}")
        raise ScenarioError(file, line, msg) from None
    except yaml.YAMLError as e:     # unmarked (a NUL byte, a bad character): one line
        raise ScenarioError(file, 0, "YAML error: " + " ".join(str(e).split())) from None
    finally:
        loader.dispose()


# A scenario has at most some thousand values (a table of points a few ten thousand); aliases
# (*name) are built once and shared, but their expanded size counts, so that a 300-byte
# "billion laughs" document is refused at once instead of being walked for minutes.
MAX_VALUES = 1_000_000


_PLAIN = ("tag:yaml.org,2002:map", "tag:yaml.org,2002:seq")


class _Builder:
    def __init__(self, loader, file):
        self.loader, self.file = loader, file
        self.done: dict[int, tuple[object, int]] = {}      # node id -> (value, expanded size)
        self.open: set[int] = set()
        self.total = 0

    def build(self, node):
        return self._build(node)[0]

    def _count(self, n, node):
        self.total += n
        if self.total > MAX_VALUES:
            raise ScenarioError(self.file, node.start_mark.line + 1,
                                f"the YAML expands to more than {MAX_VALUES:,} values "
                                "(aliases repeating aliases?); write the values out")

    def _build(self, node):
        key = id(node)
        if key in self.done:                    # an alias: the same node again
            value, size = self.done[key]
            self._count(size, node)
            return value, size
        if key in self.open:
            raise ScenarioError(self.file, node.start_mark.line + 1,
                                "a YAML alias refers to itself")
        self.open.add(key)
        file = self.file
        size = 1
        self._count(1, node)
        if isinstance(node, (yaml.MappingNode, yaml.SequenceNode)) and node.tag not in _PLAIN:
            # scalars go through the safe constructor, which refuses such tags; a tagged
            # list or mapping (!!python/object/apply:os.system [...]) must be refused here
            raise ScenarioError(file, node.start_mark.line + 1, f"the YAML tag "
                                f"{node.tag[:60]!r} is not allowed; write plain values")
        if isinstance(node, yaml.MappingNode):
            out = MDict()
            out.line = node.start_mark.line + 1
            out.lines = {}
            for knode, vnode in node.value:
                key_v, n = self._build(knode)
                size += n
                if isinstance(key_v, (dict, list)):
                    raise ScenarioError(file, knode.start_mark.line + 1,
                                        "a key must be a plain name")
                if key_v in out:
                    raise ScenarioError(file, knode.start_mark.line + 1,
                                        f"duplicate key {key_v!r} (first given on line "
                                        f"{out.lines[key_v]})")
                out[key_v], n = self._build(vnode)
                size += n
                out.lines[key_v] = knode.start_mark.line + 1
        elif isinstance(node, yaml.SequenceNode):
            items = []
            for n_ in node.value:
                v, n = self._build(n_)
                items.append(v)
                size += n
            out = MList(items)
            out.line = node.start_mark.line + 1
            out.lines = [n_.start_mark.line + 1 for n_ in node.value]
        else:
            out = self.loader.construct_object(node, deep=True)
        self.open.discard(key)
        self.done[key] = (out, size)
        return out, size
