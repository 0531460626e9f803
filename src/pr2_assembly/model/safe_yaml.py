"""``task.yaml`` read with PyYAML's safe loader, within a stated size, depth and expansion.

Aliases stay allowed (``yaml.safe_dump`` writes them for shared lists, and the worlds hold
some), but the document they expand to is counted before anything is built from it: a "billion
laughs" of a few hundred bytes would otherwise grow to gigabytes the first time it is printed.
Nesting is capped because PyYAML composes recursively (20,000 brackets is a RecursionError).
"""

from __future__ import annotations

from pathlib import Path

import yaml
from yaml.nodes import MappingNode, SequenceNode

from pr2_assembly.model.errors import TaskFileError

MAX_FILE_BYTES = 1 << 20  # 1 MiB; the largest shipped task.yaml is under 6 kB
MAX_DEPTH = 64  # nested lists/mappings; a task needs about 8
MAX_NODES = 100_000  # values after every alias is expanded; a task needs a few thousand


class _DepthError(yaml.YAMLError):
    pass


class _LimitedLoader(yaml.SafeLoader):
    """The safe loader with a cap on nesting while composing."""

    depth = 0

    def compose_node(self, parent, index):
        self.depth += 1
        try:
            if self.depth > MAX_DEPTH:
                raise _DepthError(f"nested deeper than {MAX_DEPTH} levels")
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


def load_file(path: Path):
    """The YAML document in ``path``, or a one-line :class:`TaskFileError` naming it."""
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise TaskFileError(str(path), None, f"{size:,} bytes, more than the limit of {MAX_FILE_BYTES:,}")
    try:
        return _load(path.read_bytes().decode("utf-8"), str(path))
    except _DepthError as exc:
        raise TaskFileError(str(path), None, str(exc)) from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise TaskFileError(str(path), None, f"not valid YAML ({exc})") from None


def _load(text: str, file: str):
    loader = _LimitedLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        size = _expanded_size(node, {}, set())
        if size > MAX_NODES:
            problem = f"expands to {size:,} values (aliases), more than the limit of {MAX_NODES:,}"
            raise TaskFileError(file, None, problem)
        return loader.construct_document(node)
    finally:
        loader.dispose()


def _expanded_size(node, sizes: dict, open_nodes: set) -> int:
    """Values in ``node`` with every alias expanded (memoized: the graph is a DAG of shares)."""
    key = id(node)
    if key in sizes:
        return sizes[key]
    if key in open_nodes:  # `&a [*a]`: a list that holds itself
        raise yaml.YAMLError("an alias refers to the node that holds it (recursive)")
    open_nodes.add(key)
    if isinstance(node, SequenceNode):
        children = node.value
    elif isinstance(node, MappingNode):
        children = [item for pair in node.value for item in pair]
    else:
        children = []
    total = 1
    for child in children:
        total += _expanded_size(child, sizes, open_nodes)
        if total > MAX_NODES:
            break  # enough to refuse; the rest need not be counted
    open_nodes.discard(key)
    sizes[key] = total
    return total
