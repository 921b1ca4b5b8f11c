"""Meta-tests of the public surface (numpydoc docstrings, explicit signatures), in the spirit of python-control's
tests/docstrings_test.py and tests/kwargs_test.py.

The surface is every name in the ``__all__`` of armocp and of each of its modules and subpackages
(armocp.ocp and armocp.linear included) that is a function or a class defined in armocp, and the
public methods of those classes (and of the armocp classes they inherit from). For each callable,
one test case checks its numpydoc docstring:

* it exists;
* a ``Parameters`` section lists exactly the parameters of the signature (``self`` and ``cls``
  aside; ``*args``/``**kwargs`` by their names), each as ``name : type``; a callable without
  parameters needs none. A class documents its constructor in its own docstring; a dataclass may
  document its fields (its constructor's parameters) under ``Attributes`` instead, with further
  entries only for attributes the class has (properties);
* a ``Returns`` (or, for a generator, ``Yields``) section, unless the return annotation is ``None``;
* a ``Raises`` section naming every armocp error the function raises itself (a ``raise`` of a
  subclass of :class:`armocp.errors.ArmocpError` in its own source; for a class, in ``__init__`` and
  ``__post_init__``); a documented base class covers its subclasses.

A second test checks that no public callable accepts ``**kwargs`` (main arguments positional, options
keyword-only, nothing passed on unseen), except the few
that take field names as keywords and refuse every other name (:data:`KWARGS_NAMING_FIELDS`).
"""

from __future__ import annotations

import ast
import dataclasses
import enum
import importlib
import inspect
import pkgutil
import re
import textwrap

import pytest

import armocp
from armocp.errors import ArmocpError

# Callables of armocp.ocp and armocp.linear whose docstrings do not pass yet. Those two packages are
# being rewritten by other engineers, who shrink this set as they document them: each entry is an
# expected failure that must keep failing (xfail strict), so an entry that starts to pass fails the
# test until it is removed here. No other package may be listed (test_allowlist_is_only_ocp_and_linear_...).
# What is wrong with an entry: python -m pytest tests/test_docstrings.py --runxfail -k <name>
UNDOCUMENTED_OCP_LINEAR: frozenset[str] = frozenset()


# --------------------------------------------------------------------------- the public surface
def _modules() -> list:
    """armocp and every module and subpackage below it that declares ``__all__``."""
    mods = [armocp]
    for info in pkgutil.walk_packages(armocp.__path__, "armocp."):
        mod = importlib.import_module(info.name)
        if hasattr(mod, "__all__"):
            mods.append(mod)
    return mods


def _defined_in_armocp(obj: object) -> bool:
    return (getattr(obj, "__module__", None) or "").split(".")[0] == "armocp"


def _qualname(obj: object) -> str:
    return f"{obj.__module__}.{obj.__qualname__}"


def _public_attribute(name: str) -> bool:
    return not name.startswith("_") or name == "__call__"


def _surface() -> dict[str, tuple[str, object, type | None]]:
    """Qualified name -> (kind, object, owning class) for every public callable; kind is
    "function", "class", "method" or "property"."""
    found: dict[str, tuple[str, object, type | None]] = {}
    for mod in _modules():
        for name in mod.__all__:
            obj = getattr(mod, name)
            function = inspect.isfunction(inspect.unwrap(obj))          # functools.cache'd functions too
            if not (function or inspect.isclass(obj)) or not _defined_in_armocp(obj):
                continue
            if function:
                found.setdefault(_qualname(obj), ("function", obj, None))
                continue
            found.setdefault(_qualname(obj), ("class", obj, None))
            for klass in obj.__mro__:
                if not _defined_in_armocp(klass):
                    continue
                for attr, raw in vars(klass).items():
                    if not _public_attribute(attr):
                        continue
                    key = f"{klass.__module__}.{klass.__qualname__}.{attr}"
                    if isinstance(raw, property):
                        found.setdefault(key, ("property", raw, klass))
                    elif isinstance(raw, (staticmethod, classmethod)) or inspect.isfunction(raw):
                        found.setdefault(key, ("method", getattr(klass, attr), klass))
    return dict(sorted(found.items()))


SURFACE = _surface()


# --------------------------------------------------------------------------- numpydoc sections
_SECTION = re.compile(r"^(?P<title>[A-Z][A-Za-z ]+)\n-{3,}\s*$", re.MULTILINE)


def sections(doc: str) -> dict[str, list[str]]:
    """The numpydoc sections of a (cleaned) docstring: title -> its lines."""
    out: dict[str, list[str]] = {}
    heads = list(_SECTION.finditer(doc))
    for head, nxt in zip(heads, heads[1:] + [None]):
        body = doc[head.end(): nxt.start() if nxt else len(doc)]
        out[head.group("title").strip()] = body.strip("\n").splitlines()
    return out


def entries(lines: list[str]) -> list[tuple[list[str], str | None]]:
    """The entries of a Parameters-like section: (names, type or None) for each unindented line."""
    out = []
    for line in lines:
        if not line.strip() or line[0].isspace():
            continue
        head, sep, kind = line.partition(" : ")
        names = [n.strip().lstrip("*") for n in head.split(",")]
        out.append((names, kind.strip() if sep else None))
    return out


def _signature_parameters(obj: object, kind: str) -> list[str]:
    sig = inspect.signature(obj)
    names = [p.name for p in sig.parameters.values()]
    if kind == "method" and names and names[0] in ("self", "cls"):
        names = names[1:]
    return names


def _returns_none(obj: object) -> bool:
    ann = inspect.signature(obj).return_annotation
    return ann is None or ann == "None"


def _own_constructor(cls: type) -> object | None:
    """The armocp ``__init__`` that builds instances of cls, or None (object's, Exception's, Enum's...)."""
    if issubclass(cls, enum.Enum):
        return None
    init = cls.__init__
    return init if _defined_in_armocp(init) else None


def _raised_armocp_errors(functions: list[object]) -> set[type]:
    """The armocp error classes raised by name in the source of these functions (``raise X(...)``)."""
    raised: set[type] = set()
    for fn in functions:
        fn = inspect.unwrap(fn)
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
        except (OSError, TypeError):
            continue
        names = {**fn.__globals__, **inspect.getclosurevars(fn).nonlocals}
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call)):
                continue
            target = node.exc.func
            if isinstance(target, ast.Name):
                value = names.get(target.id)
            elif isinstance(target, ast.Attribute) and isinstance(target.value, ast.Name):
                value = getattr(names.get(target.value.id), target.attr, None)
            else:
                continue
            if inspect.isclass(value) and issubclass(value, ArmocpError):
                raised.add(value)
    return raised


def problems_of(qualname: str) -> list[str]:
    """What is wrong with the docstring of one public callable (empty when nothing is)."""
    kind, obj, owner = SURFACE[qualname]
    doc = inspect.getdoc(obj)
    if not doc or not doc.strip():
        return ["no docstring"]
    if kind == "property":
        return []
    found = sections(doc)
    problems = []
    if kind == "class":
        init = _own_constructor(obj)
        params = _signature_parameters(obj, "class") if init is not None else []
        body = [init, getattr(obj, "__post_init__", None)] if init is not None else []
    else:
        params = _signature_parameters(obj, kind)
        body = [obj]
    section = "Parameters"
    if kind == "class" and dataclasses.is_dataclass(obj) and "Parameters" not in found and "Attributes" in found:
        section = "Attributes"          # a dataclass's constructor parameters are its fields
    listed = entries(found.get(section, []) + found.get("Other Parameters", []))
    names = [n for entry_names, _ in listed for n in entry_names]
    if section == "Attributes":         # further attributes may be listed, if the class has them (properties)
        names = [n for n in names if n in params or not hasattr(obj, n)]
    if params and section not in found:
        problems.append(f"no Parameters section for {params}")
    elif sorted(names) != sorted(params):
        missing = [p for p in params if p not in names]
        extra = [n for n in names if n not in params]
        problems.append(f"Parameters section does not match the signature: missing {missing}, not in the signature {extra}")
    untyped = [entry_names for entry_names, kind_line in listed if not kind_line]
    if untyped:
        problems.append(f"parameters without a type line ('name : type'): {untyped}")
    if kind != "class" and not _returns_none(obj) and not ({"Returns", "Yields"} & set(found)):
        problems.append("no Returns section (the return annotation is not None)")
    raised = _raised_armocp_errors([f for f in body if f is not None and _defined_in_armocp(f)])
    documented = set()
    for entry_names, _ in entries(found.get("Raises", [])):
        for n in entry_names:
            documented.add(getattr(armocp.errors, n.rsplit(".", 1)[-1].strip("~`: "), None))
    undocumented = sorted(e.__name__ for e in raised
                          if not any(inspect.isclass(d) and issubclass(e, d) for d in documented))
    if undocumented:
        problems.append(f"raises {undocumented} but its Raises section does not name them")
    return problems


def _case(qualname: str):
    if qualname in UNDOCUMENTED_OCP_LINEAR:
        reason = "armocp.ocp / armocp.linear: not documented yet (remove from UNDOCUMENTED_OCP_LINEAR once it passes)"
        return pytest.param(qualname, marks=pytest.mark.xfail(reason=reason, strict=True), id=qualname)
    return pytest.param(qualname, id=qualname)


# --------------------------------------------------------------------------- docstrings
@pytest.mark.parametrize("qualname", [_case(q) for q in SURFACE])
def test_public_callable_has_a_numpydoc_docstring(qualname):
    problems = problems_of(qualname)
    assert not problems, f"{qualname}: " + "; ".join(problems)


def test_the_surface_is_walked():
    """The walk finds the functions, classes, methods and properties of every package, ocp and linear too."""
    assert {"armocp.simulation.simulate", "armocp.model.ArmModel", "armocp.model.ArmModel.linear_matrices",
            "armocp.parameters.ArmParameters.paper", "armocp.parameters.ArmParameters.beta",
            "armocp.inputs.base.TorqueInput.__call__", "armocp.tasks.runner.run_problem"} <= set(SURFACE)
    assert any(q.startswith("armocp.ocp.") for q in SURFACE) and any(q.startswith("armocp.linear.") for q in SURFACE)


def test_allowlist_is_only_ocp_and_linear_and_names_what_exists():
    stale = sorted(UNDOCUMENTED_OCP_LINEAR - set(SURFACE))
    assert not stale, f"not public callables (renamed or removed? drop them from UNDOCUMENTED_OCP_LINEAR): {stale}"
    other = sorted(q for q in UNDOCUMENTED_OCP_LINEAR if not q.startswith(("armocp.ocp.", "armocp.linear.")))
    assert not other, f"only armocp.ocp and armocp.linear may be allowlisted: {other}"


def _documented(params, returns="float"):
    lines = ["Summary.", ""]
    if params:
        lines += ["Parameters", "----------"] + [f"{p} : float\n    Something [s]." for p in params] + [""]
    if returns:
        lines += ["Returns", "-------", returns]
    return "\n".join(lines)


def test_the_checker_fails_for_the_right_reasons(monkeypatch):
    """A function with a parameter missing from its docstring, without Returns or with an undocumented
    raise is reported; a complete one is not."""
    from armocp.errors import InvalidArgument

    def good(t: float, *, rtol: float = 1e-6) -> float:
        if t < 0:
            raise InvalidArgument("t")
        return t

    good.__doc__ = _documented(["t", "rtol"]) + "\n\nRaises\n------\nInvalidArgument\n    If t < 0."

    def bad(t: float, rtol: float) -> float:
        if t < 0:
            raise InvalidArgument("t")
        return t

    bad.__doc__ = _documented(["t", "atol"], returns="")

    def silent() -> None:
        """Does nothing."""

    for f in (good, bad, silent):
        f.__module__, f.__qualname__ = "armocp.fake", f.__name__
        monkeypatch.setitem(SURFACE, f"armocp.fake.{f.__name__}", ("function", f, None))
    assert problems_of("armocp.fake.good") == [] and problems_of("armocp.fake.silent") == []
    reported = " | ".join(problems_of("armocp.fake.bad"))
    assert "missing ['rtol']" in reported and "not in the signature ['atol']" in reported
    assert "no Returns section" in reported and "raises ['InvalidArgument']" in reported


# --------------------------------------------------------------------------- no **kwargs
# Public callables whose ``**`` parameter is not a catch-all: its keywords are the names of the
# object's own fields (ArmParameters fields, state names), each checked against that fixed set, and
# nothing is passed on. Every other public callable has an explicit signature.
KWARGS_NAMING_FIELDS: dict[str, str] = {
    "armocp.parameters.ArmParameters.paper": "ArmParameters fields",
    "armocp.parameters.ArmParameters.replace": "ArmParameters fields",
    "armocp.model.ArmModel.state": "state names",
}


def _accepts_var_keyword(qualname: str) -> bool:
    kind, obj, _ = SURFACE[qualname]
    if kind == "property" or (kind == "class" and _own_constructor(obj) is None):
        return False
    return any(p.kind is inspect.Parameter.VAR_KEYWORD for p in inspect.signature(obj).parameters.values())


@pytest.mark.parametrize("qualname", [q for q in SURFACE if SURFACE[q][0] != "property"])
def test_no_public_callable_takes_kwargs(qualname):
    if qualname in KWARGS_NAMING_FIELDS:
        assert _accepts_var_keyword(qualname), f"{qualname} no longer takes **: drop it from KWARGS_NAMING_FIELDS"
        return
    assert not _accepts_var_keyword(qualname), f"{qualname} accepts **kwargs (a public callable has an explicit signature)"


def test_field_keywords_refuse_other_names():
    """The ``**`` of KWARGS_NAMING_FIELDS is no catch-all: an unknown name is refused, naming it."""
    p = armocp.ArmParameters.paper()
    model = armocp.ArmModel(p, (1,))
    calls = {"armocp.parameters.ArmParameters.paper": lambda: armocp.ArmParameters.paper(lenght=3.0),
             "armocp.parameters.ArmParameters.replace": lambda: p.replace(lenght=3.0),
             "armocp.model.ArmModel.state": lambda: model.state(lenght=3.0)}
    assert set(calls) == set(KWARGS_NAMING_FIELDS)
    for qualname, call in calls.items():
        with pytest.raises((TypeError, ValueError), match="lenght"):
            call()
