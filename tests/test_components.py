"""The component registry and the contract between every reference and its student stub."""

import importlib
import inspect
import textwrap

import pytest

from mbot_lab.components import Registry, component_names, public_api, reference_module
from mbot_lab.errors import ComponentError, ConfigError, StubNotImplemented

COMPONENTS = component_names()


def _parameters(fn):
    """Names, kinds and defaults of a callable's parameters (annotations may be spelled differently;
    a class default is its name: a student edition's stub defaults to the student's own PID)."""
    return [(p.name, p.kind, p.default.__qualname__ if inspect.isclass(p.default) else repr(p.default))
            for p in inspect.signature(fn).parameters.values()]


def _signatures(obj):
    """Comparable signatures of a function, or of a class's constructor and public methods."""
    if inspect.isclass(obj):
        return {name: _parameters(getattr(obj, name)) for name in dir(obj)
                if (not name.startswith("_") or name == "__init__")
                and inspect.isfunction(getattr(obj, name))}
    if callable(obj):
        return _parameters(obj)
    return type(obj).__name__


def test_every_component_of_the_design_table_that_exists_has_a_stub():
    assert COMPONENTS, "no components found in assignments/"
    for name in COMPONENTS:
        assert reference_module(name).__doc__, f"mbot_lab/{name.replace('.', '/')}.py has no docstring"


@pytest.mark.parametrize("name", COMPONENTS)
def test_stub_offers_the_reference_api(name):
    reference = public_api(reference_module(name))
    stub = public_api(importlib.import_module(f"assignments.{name}"))
    assert sorted(stub) == sorted(reference), f"assignments/{name.replace('.', '/')}.py names differ"
    for attr, obj in reference.items():
        assert _signatures(stub[attr]) == _signatures(obj), f"{name}.{attr} signature differs"


@pytest.mark.parametrize("name", COMPONENTS)
def test_stub_functions_state_their_maths(name):
    stub = public_api(importlib.import_module(f"assignments.{name}"))
    for attr, obj in stub.items():
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert inspect.getdoc(obj), f"assignments.{name}.{attr} has no docstring"


def _fake_submission(tmp_path, name, body):
    """A submission in which every public function of component `name` runs `body`."""
    reference = public_api(reference_module(name))
    lines = []
    for attr, obj in reference.items():
        if inspect.isfunction(obj):
            lines.append(f"def {attr}(*args, **kwargs):\n    {body}\n")
    path = tmp_path.joinpath(*name.split(".")).with_suffix(".py")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))
    return [attr for attr, obj in reference.items() if inspect.isfunction(obj)], path


def _component_with_functions():
    for name in COMPONENTS:
        if any(inspect.isfunction(o) for o in public_api(reference_module(name)).values()):
            return name
    pytest.skip("no component with a public function yet")


def test_unfilled_stub_names_the_component_the_file_and_the_function(tmp_path):
    name = _component_with_functions()
    functions, path = _fake_submission(tmp_path, name, "raise NotImplementedError")
    module = Registry.from_spec(name, submission=tmp_path).load(name)
    with pytest.raises(StubNotImplemented) as info:
        getattr(module, functions[0])()
    message = str(info.value)
    assert name in message and path.name in message and f"{functions[0]}()" in message


def test_student_exception_is_one_sentence_naming_the_function(tmp_path):
    name = _component_with_functions()
    functions, _ = _fake_submission(tmp_path, name, "raise ValueError('bad shape')")
    module = Registry.from_spec(name, submission=tmp_path).load(name)
    with pytest.raises(ComponentError, match=f"{functions[0]}.*ValueError: bad shape"):
        getattr(module, functions[0])()


def test_submission_that_does_not_import_is_a_clear_error(tmp_path):
    name = COMPONENTS[0]
    path = tmp_path.joinpath(*name.split(".")).with_suffix(".py")
    path.parent.mkdir(parents=True)
    path.write_text("def broken(:\n")
    with pytest.raises(ComponentError, match="cannot be imported: SyntaxError"):
        Registry.from_spec(name, submission=tmp_path).load(name)


@pytest.mark.reference
def test_reference_is_the_default_and_all_selects_every_component():
    assert Registry().load(COMPONENTS[0]) is reference_module(COMPONENTS[0])
    assert Registry.from_spec("all").student == frozenset(COMPONENTS)


def test_unknown_component_is_refused():
    with pytest.raises(ConfigError, match="unknown component 'slam.teleport'"):
        Registry.from_spec("slam.teleport")


@pytest.mark.reference
def test_project_file_components_table(tmp_path):
    name = COMPONENTS[0]
    project = tmp_path / "mbot-lab.toml"
    project.write_text(textwrap.dedent(f"""
        submission = "student"
        [components]
        "{name}" = "student"
    """))
    registry = Registry.from_spec(None, project_file=project)
    assert registry.student == {name}
    assert registry.submission == (tmp_path / "student").resolve()
    project.write_text(f'[components]\n"{name}" = "mine"\n')
    with pytest.raises(ConfigError, match="must be \"student\" or \"reference\""):
        Registry.from_spec(None, project_file=project)
