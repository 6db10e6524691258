"""The compiled kernels: the extension module ``_wbc_kernels``, built at ``pip install``.

The hot loops of wbc (the controller tick, the simulator step) have a C++ implementation next
to the Python module whose math they implement (``wbc/controllers/momentum_balance_kernel.cpp``,
...). CMake compiles them against the Pinocchio, eigenpy and proxsuite headers and libraries
of the ``pin`` and ``proxsuite`` wheels into one top-level module, ``_wbc_kernels``; a checkout
on ``sys.path`` and an installed wheel find the same module. The Python code stays the
reference implementation: each object that can use a kernel takes ``backend="auto" |
"kernel" | "python"`` and says which one it uses, and the tests compare the two.

Set the environment variable ``WBC_KERNELS=0`` to ignore the compiled module (everything
then runs in Python).
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType
from typing import Any

from .exceptions import ChoiceError, ConfigError

BACKENDS = ("auto", "kernel", "python")

_module: ModuleType | None = None
_reason = ""
_loaded = False


def load() -> ModuleType | None:
    """The ``_wbc_kernels`` module, or None when it is not installed or disabled."""
    global _module, _reason, _loaded
    if not _loaded:
        _loaded = True
        if os.environ.get("WBC_KERNELS", "1").strip().lower() in ("0", "false", "no", "off"):
            _reason = "disabled by WBC_KERNELS=0"
        else:
            try:
                # pinocchio first: it loads the libraries and Python converters the kernels use
                pinocchio = importlib.import_module("pinocchio")
                eigenpy = importlib.import_module("eigenpy")
                import _wbc_kernels

                built = (_wbc_kernels.pinocchio_version, _wbc_kernels.eigenpy_version)
                running = (pinocchio.__version__, eigenpy.__version__)
                if built != running:
                    _reason = (
                        f"built against pinocchio/eigenpy {built}, running {running}: "
                        "reinstall wbc (pip install .) to rebuild them"
                    )
                else:
                    _module = _wbc_kernels
            except (ImportError, AttributeError) as err:
                _reason = f"{type(err).__name__}: {err}"
    return _module


def unavailable_reason() -> str:
    """Why :func:`load` returns None ("" when the kernels are available)."""
    load()
    return _reason


def resolve(backend: str, supported: bool, what: str, why_not: str = "") -> Any:
    """The kernel module to use for ``what``, or None for the Python implementation.

    Args:
        backend: ``"auto"`` (the kernel when available and ``supported``), ``"kernel"``
            (required) or ``"python"``.
        supported: Whether the kernel implements this configuration.
        what: What is being built, for the error message.
        why_not: Why the configuration is not supported, for the error message.

    Raises:
        ChoiceError: Unknown backend.
        ConfigError: ``"kernel"`` asked for but unavailable or unsupported.
    """
    if backend not in BACKENDS:
        raise ChoiceError("backend", backend, BACKENDS)
    if backend == "python":
        return None
    module = load()
    if backend == "kernel":
        if module is None:
            raise ConfigError(
                f"{what}: the compiled kernels are not available ({unavailable_reason()}); "
                "reinstall wbc with `pip install .` or use backend='python'"
            )
        if not supported:
            raise ConfigError(f"{what}: the compiled kernel does not support {why_not}")
    return module if supported else None
