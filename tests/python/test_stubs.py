"""The hand-written stubs (`_formation.pyi`) match the native module."""

from __future__ import annotations

import ast
import importlib.util
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

import formation
from formation import _formation

STUB = Path(formation.__file__).with_name("_formation.pyi")


def stub_names() -> tuple[set[str], dict[str, ast.FunctionDef]]:
    tree = ast.parse(STUB.read_text())
    top = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    top |= {n.target.id for n in tree.body if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)}
    sim = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Simulation")
    members = {n.name: n for n in sim.body if isinstance(n, ast.FunctionDef)}
    return top, members


def test_stub_is_installed_with_py_typed():
    assert STUB.exists()
    assert STUB.with_name("py.typed").exists()


def test_stub_lists_every_public_name():
    top, members = stub_names()
    public = {n for n in dir(_formation) if not n.startswith("_")} | {"__version__"}
    assert public == top - {n for n in top if n.startswith("_") and n != "__version__"}
    runtime = {n for n in vars(_formation.Simulation) if not n.startswith("_")}
    assert runtime == set(members)


def test_stub_signatures_match_runtime():
    _, members = stub_names()
    for name, node in members.items():
        attr = inspect.getattr_static(_formation.Simulation, name)
        if not callable(getattr(_formation.Simulation, name)):
            continue  # a property
        runtime = [p for p in inspect.signature(getattr(_formation.Simulation, name)).parameters if p != "self"]
        args = node.args
        stub = [a.arg for a in args.posonlyargs + args.args if a.arg != "self"]
        assert stub == runtime, name
        assert isinstance(attr, staticmethod) == any(
            isinstance(d, ast.Name) and d.id == "staticmethod" for d in node.decorator_list
        ), name


@pytest.mark.skipif(importlib.util.find_spec("mypy") is None, reason="mypy is not installed")
def test_stubtest():
    result = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "formation._formation"],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr
