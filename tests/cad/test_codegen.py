"""Part's operation methods are generated from the registry, and the checked-in module is current (the CI check)."""

from __future__ import annotations

import inspect

import pytest

from cadforge.cad.codegen import TARGET, main, render_modules, stale
from cadforge.cad.parameters import Parameters
from cadforge.cad.part import Part
from cadforge.cad.vocabulary import BY_METHOD
from cadforge.errors import OperationError


def test_checked_in_modules_are_current() -> None:
    assert not stale(), "cadforge/cad/part_operations/ is stale: run python -m cadforge.cad.codegen"
    assert main(["--check"]) == 0
    assert sorted(render_modules()) == sorted(p.name for p in TARGET.glob("*.py"))


def test_every_operation_is_an_explicit_method_with_the_registry_signature() -> None:
    for spec in BY_METHOD.values():
        method = getattr(Part, spec.method)
        params = list(inspect.signature(method).parameters.values())
        assert [p.name for p in params] == ["self", "name", *(a.name for a in spec.args), "semantic_type"]
        assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in params[1:])
        for param, arg in zip(params[2:], spec.args):
            assert (param.default is inspect.Parameter.empty) == arg.required, f"{spec.method}({arg.name})"
            if not arg.required:
                assert repr(param.default) == repr(arg.default)
        assert spec.token in (method.__doc__ or "")


def test_a_call_outside_the_signature_names_the_feature_and_argument() -> None:
    params = Parameters()
    params.add("size", 10.0, min=1, max=20, semantic_type="overall_size")
    part = Part("p", parameters=params)
    with pytest.raises(OperationError, match=r"part.box\(name='b'\): unexpected keyword argument 'depth'"):
        part.box(name="b", length=params["size"], width=params["size"], height=params["size"], depth=1)  # type: ignore[call-arg]
    with pytest.raises(OperationError, match=r"part.box\(name=None\): missing required argument 'height'"):
        part.box(length=params["size"], width=params["size"])  # type: ignore[call-arg]
    with pytest.raises(OperationError, match="keyword arguments only"):
        part.box(params["size"])  # type: ignore[misc]
    assert not part.nodes
    handle = part.box(name="block", length=params["size"], width=params["size"], height=params["size"])
    node = part.nodes[0]
    assert (handle.id, node.name, node.semantic_type, node.label, node.role) == ("box_001", "block", "main_body", "Box", "primary_body")
    assert "origin" not in node.args  # only what the call passed is recorded
