"""Every public function and method has a docstring that documents each of its arguments."""

import inspect
import re

import pytest

import wmrdyn


def public_callables():
    for name in wmrdyn.__all__:
        obj = getattr(wmrdyn, name)
        if inspect.isclass(obj):
            yield name, obj
            for attr, member in vars(obj).items():
                if not attr.startswith("_") and (inspect.isfunction(member) or isinstance(member, (classmethod, staticmethod))):
                    yield f"{name}.{attr}", getattr(obj, attr)
        elif callable(obj):
            yield name, obj


CALLABLES = sorted(public_callables(), key=lambda item: item[0])


@pytest.mark.parametrize("name, obj", CALLABLES, ids=[n for n, _ in CALLABLES])
def test_documented(name, obj):
    doc = inspect.getdoc(obj)
    assert doc and len(doc) > 20, f"{name} has no docstring"
    try:
        params = inspect.signature(obj).parameters
    except (TypeError, ValueError):
        return
    text = doc + (inspect.getdoc(obj.__init__) or "" if inspect.isclass(obj) else "")
    for p in params:
        if p in ("self", "cls") or params[p].kind in (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD):
            continue
        assert re.search(rf"\b{re.escape(p)}\b", text), f"{name}: argument {p!r} is not documented"


def test_there_is_something_to_check():
    assert len(CALLABLES) > 30
