"""The simulator knows nothing of its callers: no module of `mbot_lab/sim/` imports the sources
(which wrap it), the commands or the experiments (which run it), not even inside a function."""

import ast
from pathlib import Path

import pytest

import mbot_lab

SIM = Path(mbot_lab.__file__).parent / "sim"
ABOVE = ("mbot_lab.sources", "mbot_lab.commands", "mbot_lab.experiments")


def imported_modules(source: str, package: str) -> set[str]:
    """Every module an `import` or `from … import` of `source` names, anywhere in the file;
    relative imports are resolved against `package`."""
    names = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")[:len(package.split(".")) - node.level + 1] if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return names


def upward(names) -> list[str]:
    return sorted(n for n in names if any(n == layer or n.startswith(layer + ".") for layer in ABOVE))


def test_the_check_sees_imports_inside_functions_and_relative_ones():
    source = ("import numpy\n"
              "def f():\n    from mbot_lab.sources.sim import SimSource\n"
              "def g():\n    from .. import commands\n    import mbot_lab.experiments.replay\n")
    assert upward(imported_modules(source, "mbot_lab.sim")) == [
        "mbot_lab.commands", "mbot_lab.experiments.replay", "mbot_lab.sources.sim",
        "mbot_lab.sources.sim.SimSource"]


@pytest.mark.parametrize("path", sorted(SIM.glob("*.py")), ids=lambda p: p.name)
def test_the_simulator_imports_nothing_above_it(path):
    assert upward(imported_modules(path.read_text(), "mbot_lab.sim")) == []
