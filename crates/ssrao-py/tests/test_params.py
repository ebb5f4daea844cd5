"""`ssrao.AoParams` over the knob table, and the type stubs that describe it."""

import ast
from pathlib import Path

import pytest

import ssrao

STUB = Path(ssrao.__file__).with_name("__init__.pyi")


def test_every_knob_is_an_attribute_with_its_preset_value():
    knobs = ssrao.AoParams.knobs()
    names = [k["name"] for k in knobs]
    assert {"estimator", "directions", "steps", "radius_fraction", "radius_world", "depth_ratio"} <= set(names)
    default = ssrao.AoParams()
    values = default.to_dict()
    for knob in knobs:
        value = getattr(default, knob["name"])
        if value is None:
            assert knob["optional"], knob["name"]
            continue
        assert values[knob["name"]] == value
        kind = {"int": int, "float": float, "bool": bool, "choice": str}[knob["kind"]]
        assert type(value) is kind, (knob["name"], value)
        if knob["kind"] == "choice":
            assert value in knob["choices"]
    assert default.radius_fraction == 0.1  # the f32's shortest decimal
    assert set(ssrao.presets()) >= {"fast", "default", "high"}
    assert ssrao.AoParams("high") != default and ssrao.AoParams("default") == default


def test_setting_checks_the_range_and_the_type():
    params = ssrao.AoParams("fast", directions=12)
    assert params.directions == 12 and params.estimator == ssrao.AoParams("fast").estimator
    params.radius_world = 0.5
    assert params.radius_world == 0.5 and params.radius_fraction is None
    params.radius_world = None
    assert params.radius_world is None and params.radius_fraction is not None
    params.estimator = "horizon"
    assert params.estimator == "horizon"
    for name, value, message in [
        ("directions", 0, "directions must be between 1 and 256"),
        ("directions", 2.5, "directions must be a whole number"),
        ("directions", True, "directions must be a whole number"),
        ("estimator", "best", "estimator: 'best' is not one of seed, horizon, bitmask"),
        ("rotate", 1, "rotate must be true or false"),
        ("thickness", float("nan"), "thickness must be"),
        ("directions", None, "directions cannot be None"),
    ]:
        with pytest.raises(ValueError) as error:
            setattr(params, name, value)
        assert message in str(error.value), (message, str(error.value))
    with pytest.raises(AttributeError, match="no parameter 'colour'"):
        params.colour = 1
    steps = params.steps
    copy = params.replace(steps=steps + 1)
    assert copy.steps == steps + 1 and params.steps == steps
    assert "directions=12" in repr(params)
    assert "radius_world" in dir(params)


def test_help_lists_every_knob_with_its_default():
    doc = ssrao.AoParams.__doc__
    for knob in ssrao.AoParams.knobs():
        assert f"\n{knob['name']} = " in doc, knob["name"]
    assert "fov" in ssrao.ao.__doc__ and "depth_kind" in ssrao.ao.__doc__


def test_the_stubs_declare_every_knob_and_function():
    tree = ast.parse(STUB.read_text())
    classes = {node.name: node for node in tree.body if isinstance(node, ast.ClassDef)}
    declared = {
        node.target.id
        for node in classes["AoParams"].body
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
    }
    assert declared == {k["name"] for k in ssrao.AoParams.knobs()}
    functions = {node.name for node in tree.body if isinstance(node, ast.FunctionDef)}
    assert {"ao", "load", "compare", "presets"} <= functions
    assert {"render", "reference"} <= {n.name for n in classes["Scene"].body if isinstance(n, ast.FunctionDef)}
    # Every keyword of ssrao.ao is in its stub.
    import inspect

    stub_ao = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "ao")
    stub_names = {a.arg for a in stub_ao.args.args + stub_ao.args.kwonlyargs}
    assert stub_names == set(inspect.signature(ssrao.ao).parameters) - {"knobs"}


def test_presets_as_an_enum():
    assert [p.value for p in ssrao.Preset] == ssrao.presets()
    assert ssrao.Preset.HIGH == "high" and ssrao.Preset.HIGH.params() == ssrao.AoParams("high")
    tree = ast.parse(STUB.read_text())
    stub = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Preset")
    declared = [n.targets[0].id for n in stub.body if isinstance(n, ast.Assign)]
    assert declared == [p.name for p in ssrao.Preset]
