"""The layers of docs/design.md hold: import-linter's contracts, and no cycle between the siblings
of any package, the five top-level packages included (scripts/package_cycles.py)."""
import os
import subprocess
import sys

import grimp
import pytest

pytestmark = pytest.mark.unit

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import package_cycles  # noqa: E402


def test_lint_imports_keeps_every_contract():
    lint = os.path.join(os.path.dirname(sys.executable), "lint-imports")
    out = subprocess.run([lint], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "0 broken" in out.stdout


def test_the_project_has_no_package_cycle():
    assert package_cycles.main([]) == 0


def test_the_cycle_check_finds_a_cycle_between_siblings():
    g = grimp.ImportGraph()
    for m in ("pkg", "pkg.a", "pkg.a.x", "pkg.b", "pkg.c"):
        g.add_module(m)
    g.add_import(importer="pkg.a.x", imported="pkg.b")
    g.add_import(importer="pkg.b", imported="pkg.a")
    g.add_import(importer="pkg.c", imported="pkg.b")
    children = sorted(g.find_children("pkg"))
    edges = package_cycles.sibling_edges(g, children)
    assert edges == {("pkg.a", "pkg.b"): 1, ("pkg.b", "pkg.a"): 1, ("pkg.c", "pkg.b"): 1}
    assert package_cycles.cycles(children, edges) == [["pkg.a", "pkg.b"]]


def test_a_chain_without_a_back_edge_is_no_cycle():
    nodes = ["a", "b", "c"]
    assert package_cycles.cycles(nodes, {("a", "b"): 2, ("b", "c"): 1, ("a", "c"): 1}) == []
