"""Print the import graph between the project's packages and exit non-zero if it has a cycle.

At every level the nodes are siblings: the five top-level packages, then the children (modules
and subpackages) of each package. Sibling a imports sibling b when any module under a imports any
module under b. This is import-linter's `acyclic_siblings` notion, applied also across the top-level
packages, which no single import-linter contract covers. The graph is read with grimp (the engine
of import-linter); strongly connected components come from scipy.

    .venv/bin/python scripts/package_cycles.py [--edges]
"""
from __future__ import annotations

import argparse
import sys

import grimp
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

ROOTS = ("core", "planner", "fgtip", "drivers", "scenes")


def sibling_edges(graph: grimp.ImportGraph, children: list[str]) -> dict[tuple[str, str], int]:
    """(importing sibling, imported sibling) -> number of module imports from the one to the other."""
    def owner(module: str) -> str | None:
        return next((c for c in children if module == c or module.startswith(c + ".")), None)

    edges: dict[tuple[str, str], int] = {}
    for c in children:
        for importer in {c} | graph.find_descendants(c) if graph.find_children(c) else {c}:
            for imported in graph.find_modules_directly_imported_by(importer):
                b = owner(imported)
                if b is not None and b != c:
                    edges[(c, b)] = edges.get((c, b), 0) + 1
    return edges


def cycles(nodes: list[str], edges: dict[tuple[str, str], int]) -> list[list[str]]:
    """The strongly connected components with more than one node."""
    index = {n: i for i, n in enumerate(nodes)}
    rows = [index[a] for a, _ in edges]
    cols = [index[b] for _, b in edges]
    adjacency = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(nodes), len(nodes)))
    _, label = connected_components(adjacency, directed=True, connection="strong")
    groups: dict[int, list[str]] = {}
    for n, k in zip(nodes, label):
        groups.setdefault(int(k), []).append(n)
    return [sorted(g) for g in groups.values() if len(g) > 1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--edges", action="store_true", help="print every sibling edge with its import count")
    args = parser.parse_args(argv)
    graph = grimp.build_graph(*ROOTS)
    levels = [("(top level)", list(ROOTS))]
    levels += [(p, sorted(graph.find_children(p))) for p in sorted(graph.modules) if graph.find_children(p)]
    found = 0
    for parent, children in levels:
        edges = sibling_edges(graph, children)
        if args.edges and edges:
            print(parent)
            for (a, b), n in sorted(edges.items()):
                print(f"    {a} -> {b}  ({n})")
        for group in cycles(children, edges):
            found += 1
            print(f"cycle in {parent}: " + " <-> ".join(group))
            for (a, b), n in sorted(edges.items()):
                if a in group and b in group:
                    print(f"    {a} -> {b}  ({n})")
    print(f"{len(levels)} packages checked, {found} cycles")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
