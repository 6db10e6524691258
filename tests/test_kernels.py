"""The compiled kernels (wbc.kernels): present wherever wbc was installed with pip."""

import os

import pytest

import wbc
from wbc.exceptions import ChoiceError, ConfigError


@pytest.mark.skipif(
    os.environ.get("WBC_KERNELS", "1") == "0", reason="kernels disabled by WBC_KERNELS=0"
)
def test_the_kernels_are_installed_and_load():
    """`pip install .` (the README's commands, CI) compiles them: a missing module fails here
    instead of every kernel test skipping silently."""
    assert wbc.kernels.load() is not None, wbc.kernels.unavailable_reason()
    assert wbc.kernels.unavailable_reason() == ""
    assert "MomentumBalanceKernel" in dir(wbc.kernels.load())


def test_resolve_backends(monkeypatch):
    with pytest.raises(ChoiceError):
        wbc.kernels.resolve("gpu", True, "thing")
    assert wbc.kernels.resolve("python", True, "thing") is None
    # a configuration the kernel does not support: Python under "auto", an error if demanded
    assert wbc.kernels.resolve("auto", False, "thing") is None
    if wbc.kernels.load() is not None:
        with pytest.raises(ConfigError, match="does not support the moon"):
            wbc.kernels.resolve("kernel", False, "thing", "the moon")
    # without the module (as with WBC_KERNELS=0): "auto" falls back, "kernel" explains
    monkeypatch.setattr(wbc.kernels, "_module", None)
    monkeypatch.setattr(wbc.kernels, "_loaded", True)
    monkeypatch.setattr(wbc.kernels, "_reason", "disabled by WBC_KERNELS=0")
    assert wbc.kernels.resolve("auto", True, "thing") is None
    with pytest.raises(ConfigError, match="WBC_KERNELS=0"):
        wbc.kernels.resolve("kernel", True, "thing")


def test_kernels_built_against_other_libraries_are_refused(monkeypatch):
    """A module compiled against another pinocchio or eigenpy would not match their C++
    classes: load() refuses it and says to reinstall (everything then runs in Python)."""
    module = wbc.kernels.load()
    if module is None:
        pytest.skip("the compiled kernels are not installed")
    monkeypatch.setattr(module, "pinocchio_version", "0.0.1")
    monkeypatch.setattr(wbc.kernels, "_module", None)
    monkeypatch.setattr(wbc.kernels, "_loaded", False)
    monkeypatch.setattr(wbc.kernels, "_reason", "")
    assert wbc.kernels.load() is None
    assert "reinstall" in wbc.kernels.unavailable_reason()
    assert "0.0.1" in wbc.kernels.unavailable_reason()


def test_the_type_stubs_describe_the_compiled_module():
    """stubs/_wbc_kernels.pyi (installed beside the module) names exactly what the module
    exports: its classes, their public methods and properties, and the result codes."""
    import ast
    import pathlib

    module = wbc.kernels.load()
    if module is None:
        pytest.skip("the compiled kernels are not installed")
    stub = ast.parse(
        (pathlib.Path(__file__).parents[1] / "stubs" / "_wbc_kernels.pyi").read_text()
    )
    classes = {n.name: n for n in stub.body if isinstance(n, ast.ClassDef)}
    for name in ("MomentumBalanceKernel", "ContactStepKernel", "Code", "Law"):
        assert name in classes and hasattr(module, name)
    for name in ("MomentumBalanceKernel", "ContactStepKernel"):
        declared = {
            n.name if isinstance(n, ast.FunctionDef) else n.target.id  # type: ignore[union-attr]
            for n in classes[name].body
            if isinstance(n, ast.FunctionDef | ast.AnnAssign)
        } - {"__init__"}
        compiled = {a for a in dir(getattr(module, name)) if not a.startswith("_")}
        assert declared == compiled, name
    # the codes Python compares with: one source (the C++ enum), each declared in the stub
    declared = {n.target.id for n in classes["Code"].body if isinstance(n, ast.AnnAssign)}
    assert set(module.Code.names) <= declared
