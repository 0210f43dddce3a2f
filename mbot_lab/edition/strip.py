"""A reference module without the student's answers: its interface, and shells for the rest.

What a withheld component's module keeps is decided by its stub (`assignments/<component>.py`):

* kept whole — imports, constants, ``__all__``, and the classes the stub imports from the
  reference (its interface: ``ActionParams``, ``PlanResult``, ``Calibration``);
* kept, with the stub's methods stripped — a class the stub imports *and* subclasses
  (``ParticleFilter``: the constructor is given, ``update`` is the student's);
* a shell — every other public function and class, and every method of a class the stub
  defines: the signature and docstring, and a body that raises `mbot_lab.edition.withheld`;
* dropped — private helpers no kept code uses, and imports nothing uses any more.

`withheld_bodies` lists what a shell replaced (the function's qualified name and its source), for
the edition's check that none of it is left anywhere.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, field

__all__ = ["StubPlan", "interface_names", "kept_source", "stub_plan", "strip_source", "withheld_bodies"]

_RAISE = "_withheld"


@dataclass(frozen=True)
class StubPlan:
    """imports: names the stub imports from the reference module; functions: top-level functions
    the stub defines; classes: {class: methods the stub defines}; subclassed: classes the stub
    defines over the reference's own (``class ParticleFilter(_Reference)``)."""

    imports: frozenset[str]
    functions: frozenset[str]
    classes: dict[str, frozenset[str]] = field(default_factory=dict)
    subclassed: frozenset[str] = frozenset()


def stub_plan(stub_source: str, reference_module: str) -> StubPlan:
    """What the stub of `reference_module` (e.g. ``mbot_lab.slam.action_model``) asks for."""
    tree = ast.parse(stub_source)
    imports, aliases, functions, classes, subclassed = set(), {}, set(), {}, set()
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.module == reference_module:
            for alias in node.names:
                imports.add(alias.name)
                aliases[alias.asname or alias.name] = alias.name
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            functions.add(node.name)
        elif isinstance(node, ast.ClassDef):
            classes[node.name] = frozenset(n.name for n in node.body
                                           if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)))
            bases = {aliases.get(b.id) for b in node.bases if isinstance(b, ast.Name)}
            if node.name in bases:
                subclassed.add(node.name)
    return StubPlan(frozenset(imports), frozenset(functions), classes, frozenset(subclassed))


def _span(node: ast.AST) -> tuple[int, int]:
    """First and last line (1-based, inclusive) of a node with its decorators."""
    first = min([node.lineno] + [d.lineno for d in getattr(node, "decorator_list", [])])
    return first, node.end_lineno


def _shell(node, lines: list[str], component: str, qualname: str) -> str:
    """The function's own lines up to its docstring's end, then a body that raises."""
    first, _ = _span(node)
    statement = node.body[0]
    has_doc = ast.get_docstring(node, clean=False) is not None
    head_end = statement.end_lineno if has_doc else statement.lineno - 1
    indent = lines[statement.lineno - 1][:statement.col_offset] if has_doc or statement.lineno > node.lineno \
        else " " * (node.col_offset + 4)
    head = "".join(lines[first - 1:head_end])
    return head + f"{indent}raise {_RAISE}({component!r}, {qualname!r})\n"


def _class_shell(node: ast.ClassDef, lines: list[str], methods: set[str], component: str) -> str:
    """The class's header, docstring and class-level assignments, and shells of `methods`."""
    first, _ = _span(node)
    statement = node.body[0]
    text = "".join(lines[first - 1:statement.lineno - 1])
    for item in node.body:
        if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef)):
            if item.name in methods:
                text += "\n" + _shell(item, lines, component, f"{node.name}.{item.name}")
        elif isinstance(item, (ast.Expr, ast.Assign, ast.AnnAssign, ast.Pass)):
            a, b = _span(item)
            text += "".join(lines[a - 1:b])
    return text


def _names_used(nodes) -> set[str]:
    return {n.id for node in nodes for n in ast.walk(node) if isinstance(n, ast.Name)}


def _decide(tree: ast.Module, plan: StubPlan) -> dict[int, str]:
    """For each top-level node index: "keep", "partial", "shell", "class-shell" or "drop"."""
    decision: dict[int, str] = {}
    for i, node in enumerate(tree.body):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            if node.name in plan.imports and node.name not in plan.functions:
                decision[i] = "keep"
            elif node.name.startswith("_"):
                decision[i] = "drop"
            else:
                decision[i] = "shell"
        elif isinstance(node, ast.ClassDef):
            has_code = any(isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) for n in node.body)
            if node.name in plan.subclassed:
                decision[i] = "partial"
            elif node.name in plan.imports and node.name not in plan.classes:
                decision[i] = "keep"
            elif not has_code:
                decision[i] = "keep"
            elif node.name.startswith("_"):
                decision[i] = "drop"
            else:
                decision[i] = "class-shell"
        else:
            decision[i] = "keep"
    # a private helper that kept code still uses stays (it is the interface's, not the answer's)
    while True:
        kept = [tree.body[i] for i, d in decision.items() if d == "keep"]
        used = _names_used(kept)
        revived = [i for i, d in decision.items() if d == "drop" and tree.body[i].name in used]
        if not revived:
            return decision
        for i in revived:
            decision[i] = "keep"


def strip_source(source: str, component: str, plan: StubPlan, gone: frozenset[str] = frozenset()) -> str:
    """The edition's text of a withheld reference module (see the module docstring); imports of
    the modules in `gone` (helpers the edition leaves out) are dropped."""
    tree = ast.parse(source)
    lines = source.splitlines(keepends=True)
    decision = _decide(tree, plan)
    replacements: list[tuple[int, int, str]] = []
    for i, node in enumerate(tree.body):
        what = decision[i]
        if what == "keep":
            continue
        first, last = _span(node)
        if what == "drop":
            replacements.append((first, last, ""))
        elif what == "shell":
            replacements.append((first, last, _shell(node, lines, component, node.name)))
        elif what == "class-shell":
            methods = set(plan.classes.get(node.name, ()))
            methods |= {n.name for n in node.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))
                        and (not n.name.startswith("_") or n.name == "__init__")}
            replacements.append((first, last, _class_shell(node, lines, methods, component)))
        elif what == "partial":
            for item in node.body:
                if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef)) \
                        and item.name in plan.classes.get(node.name, ()):
                    a, b = _span(item)
                    replacements.append((a, b, _shell(item, lines, component, f"{node.name}.{item.name}")))
    for first, last, text in sorted(replacements, reverse=True):
        lines[first - 1:last] = [text] if text else []
    stripped = "".join(lines)
    return _prune_imports(_add_raise_import(stripped) if replacements else stripped, gone)


def _add_raise_import(source: str) -> str:
    tree = ast.parse(source)
    at = 0
    for i, node in enumerate(tree.body):
        docstring = i == 0 and isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)
        future = isinstance(node, ast.ImportFrom) and node.module == "__future__"
        if docstring or future:
            at = node.end_lineno
    lines = source.splitlines(keepends=True)
    lines.insert(at, f"\nfrom mbot_lab.edition import withheld as {_RAISE}\n")
    return "".join(lines)


def _prune_imports(source: str, gone: frozenset[str] = frozenset()) -> str:
    """Drop the imported names nothing in `source` uses any more (nor ``__all__`` names), and
    every import of a module in `gone`."""
    tree = ast.parse(source)
    used = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    used |= {n.value.id for n in ast.walk(tree) if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name)}
    exported = set()
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "__all__" for t in node.targets):
            exported = {e.value for e in getattr(node.value, "elts", []) if isinstance(e, ast.Constant)}
    # names in string annotations ("Planner") count as used
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value.isidentifier():
            used.add(node.value)
    lines = source.splitlines(keepends=True)
    edits = []
    for node in tree.body:
        if not isinstance(node, (ast.Import, ast.ImportFrom)) or getattr(node, "module", "") == "__future__":
            continue
        if isinstance(node, ast.ImportFrom) and node.module in gone:
            keep = []
        else:
            keep = [a for a in node.names if (a.asname or a.name).split(".")[0] in used | exported
                    and not (isinstance(node, ast.Import) and a.name in gone)]
        if len(keep) == len(node.names):
            continue
        text = ""
        if keep:
            clone = type(node)(**{**{f: getattr(node, f) for f in node._fields}, "names": keep})
            text = ast.unparse(ast.fix_missing_locations(clone)) + "\n"
        edits.append((node.lineno, node.end_lineno, text))
    for first, last, text in sorted(edits, reverse=True):
        lines[first - 1:last] = [text] if text else []
    return "".join(lines)


def function_body(source: str, fn: ast.FunctionDef | ast.AsyncFunctionDef) -> str:
    """The source of `fn`'s statements (a function parsed from `source`) without its docstring:
    what must not appear anywhere in a student edition; "" for a body that is only a docstring."""
    statements = fn.body[1:] if ast.get_docstring(fn, clean=False) is not None else fn.body
    return "".join(ast.get_source_segment(source, s, padded=True) + "\n" for s in statements)


def withheld_bodies(source: str, component: str, plan: StubPlan) -> dict[str, str]:
    """{qualified name: body source without its docstring} of everything `strip_source` replaces
    or drops in `source`."""
    tree = ast.parse(source)
    decision = _decide(tree, plan)
    bodies: dict[str, str] = {}
    for i, node in enumerate(tree.body):
        what = decision[i]
        if what in ("shell", "drop") and isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            bodies[node.name] = function_body(source, node)
        elif what in ("class-shell", "drop", "partial") and isinstance(node, ast.ClassDef):
            chosen = plan.classes.get(node.name, ()) if what == "partial" else None
            for item in node.body:
                if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef)) and (
                        chosen is None or item.name in chosen):
                    bodies[f"{node.name}.{item.name}"] = function_body(source, item)
    return {k: v for k, v in bodies.items() if v.strip()}


def interface_names(component: str, reference_source: str, stub_source: str) -> set[str]:
    """The names of the reference module that an edition withholding it keeps as they are (its
    interface), plus everything the module imports: what a check may use without a recording."""
    plan = stub_plan(stub_source, f"mbot_lab.{component}")
    tree = ast.parse(reference_source)
    decision = _decide(tree, plan)
    names = set()
    for i, node in enumerate(tree.body):
        if decision[i] != "keep":
            continue
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names |= {(a.asname or a.name).split(".")[0] for a in node.names}
        elif isinstance(node, ast.Assign):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names


def kept_source(source: str, plan: StubPlan) -> str:
    """The text `strip_source` keeps of `source` as it is: the kept top-level nodes and the kept
    methods of the classes it strips in part."""
    tree = ast.parse(source)
    decision = _decide(tree, plan)
    parts = []
    for i, node in enumerate(tree.body):
        if decision[i] == "keep":
            parts.append(ast.get_source_segment(source, node) or "")
        elif decision[i] == "partial":
            parts += [ast.get_source_segment(source, item) or "" for item in node.body
                      if not (isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef))
                              and item.name in plan.classes.get(node.name, ()))]
    return "\n".join(parts)
