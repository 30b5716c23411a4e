"""Every public function and method of the wheeled modules documents every one of its parameters."""

import inspect

import pytest

from wmrdyn.wheeled import drives

from wmrdyn.wheeled import robot

from wmrdyn.wheeled import steering

from wmrdyn.engine import simulate as engine_simulate  # simulate / simulate_batch run every wheeled robot

from wmrdyn.wheeled import wheels

MODULES = (wheels, steering, robot, drives, engine_simulate)


def _public():
    for module in MODULES:
        for name in module.__all__:
            obj = getattr(module, name)
            if inspect.isclass(obj):
                yield f"{name}", obj, obj.__doc__  # the class documents its constructor
                for attr, member in vars(obj).items():
                    if not attr.startswith("_") and inspect.isfunction(member):
                        yield f"{name}.{attr}", member, member.__doc__
            elif inspect.isfunction(obj):
                yield name, obj, obj.__doc__


@pytest.mark.parametrize("name, obj, doc", [pytest.param(*case, id=case[0]) for case in _public()])
def test_documents_every_parameter(name, obj, doc):
    assert doc, f"{name} has no docstring"
    params = [p for p in inspect.signature(obj).parameters if p not in ("self", "cls")]
    missing = [p for p in params if p not in doc]
    assert not missing, f"{name} does not document {missing}"
