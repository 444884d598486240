"""The type stubs (parvis/__init__.pyi) declare every public name of the extension with its
parameters, and every function and class has documentation for help()."""
import ast
import inspect
import re
from pathlib import Path

import parvis
import parvis._parvis as ext

STUB = Path(parvis.__file__).with_name("__init__.pyi")


def stub_tree():
    tree = ast.parse(STUB.read_text())
    funcs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    classes = {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}
    return funcs, classes


def params_of_stub(fn):
    a = fn.args
    return [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs if x.arg != "self"]


def params_of_binding(obj):
    # pybind11 writes the signature as the docstring's first line: name(a: T, *, b: U = 1) -> R
    first = (obj.__doc__ or "").splitlines()[0]
    inner = first[first.index("(") + 1:first.rindex(")")]
    names = []
    depth = 0
    token = ""
    for ch in inner + ",":
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        if ch == "," and depth == 0:
            name = token.strip().split(":")[0].strip()
            if name and name not in ("self", "*") and not name.startswith("**"):
                names.append(name)
            token = ""
        else:
            token += ch
    return names


def public(module):
    return {n: getattr(module, n) for n in dir(module) if not n.startswith("_")}


def test_every_function_is_in_the_stubs_with_its_parameters():
    funcs, classes = stub_tree()
    for name, obj in public(ext).items():
        if inspect.isclass(obj):
            assert name in classes, f"class {name} is missing from {STUB.name}"
            continue
        assert name in funcs, f"{name} is missing from {STUB.name}"
        assert params_of_stub(funcs[name]) == params_of_binding(obj), name
    assert "run_loop" in funcs
    extra = (set(funcs) | set(classes)) - set(public(ext)) - {"run_loop"}
    assert not extra, f"declared in {STUB.name} but not in the module: {extra}"


def test_every_class_member_is_in_the_stubs():
    _, classes = stub_tree()
    for name, cls in public(ext).items():
        if not inspect.isclass(cls):
            continue
        declared = {n.name for n in classes[name].body if isinstance(n, ast.FunctionDef)}
        declared |= {n.target.id for n in classes[name].body if isinstance(n, ast.AnnAssign)}
        members = {m for m in vars(cls) if not m.startswith("_")}
        assert members <= declared, f"{name}: not in the stubs: {members - declared}"


def test_help_is_useful():
    for name, obj in public(ext).items():
        doc = obj.__doc__ or ""
        lines = [line for line in doc.splitlines() if line.strip()]
        # The signature line plus at least one line saying what it does.
        assert len(lines) >= 2 or (inspect.isclass(obj) and len(doc) > 20), name
    doc = parvis.stereo_cvf.__doc__
    assert "num_disparities: int = 64" in doc and "alpha: float = 0.9," in doc
    assert re.search(r"Bit-identical", doc)
