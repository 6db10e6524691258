"""One exception tree for everything ``wbc`` raises on purpose.

Every error a user can trigger with bad input is a :class:`WbcError`. Subclasses carry the
offending item as attributes and, where there is a finite set of valid choices, list them in
the message, so that a typo is fixed from the message alone::

    try:
        robot.frame_id("l_sol")
    except wbc.FrameNotFound as err:
        print(err.name, err.available[:3])
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any


def _choices(available: Iterable[str], limit: int = 40) -> str:
    names = sorted(set(available))
    shown = ", ".join(names[:limit])
    more = f", ... ({len(names) - limit} more)" if len(names) > limit else ""
    return f"[{shown}{more}]"


class WbcError(Exception):
    """Root of every exception raised by ``wbc`` on purpose."""


class NotFound(WbcError, KeyError):
    """A name looked up among a finite set of choices does not exist.

    Attributes:
        kind: What was looked up ("robot", "frame", "joint", ...).
        name: The name that was asked for.
        available: The valid names.
    """

    kind = "item"

    def __init__(self, name: str, available: Iterable[str] = ()) -> None:
        self.name = name
        self.available: list[str] = sorted(set(available))
        super().__init__(name)

    def __str__(self) -> str:
        return f"unknown {self.kind} {self.name!r}; available: {_choices(self.available)}"


class RobotNotFound(NotFound):
    """No robot of that name is declared in ``robots/``."""

    kind = "robot"


class FrameNotFound(NotFound):
    """The frame is not in the Pinocchio model (Pinocchio itself would return an index)."""

    kind = "frame"


class JointNotFound(NotFound):
    """The joint is not in the Pinocchio model."""

    kind = "joint"


class ContactNotFound(NotFound):
    """The contact is not declared for this robot."""

    kind = "contact"


class LinkNotFound(NotFound):
    """The link is not in the robot description."""

    kind = "link"


class PathNotFound(NotFound):
    """A sensor or actuator path that the simulator does not know."""

    kind = "path"


class ChoiceError(NotFound, ValueError):
    """An option given as a string is not one of the accepted values."""

    kind = "option value"

    def __init__(self, option: str, name: str, available: Iterable[str]) -> None:
        self.option = option
        super().__init__(name, available)

    def __str__(self) -> str:
        choices = _choices(self.available)
        return f"{self.option}={self.name!r} is not valid; choose one of {choices}"


class ResourceNotFound(WbcError, FileNotFoundError):
    """A file the robot needs (URDF, SRDF, mesh, data folder) cannot be found.

    Attributes:
        path: The path that was looked for.
        hint: What to do about it.
    """

    def __init__(self, path: Any, hint: str = "") -> None:
        self.path = str(path)
        self.hint = hint
        super().__init__(f"cannot find {self.path}" + (f": {hint}" if hint else ""))

    def __str__(self) -> str:
        return str(self.args[0])


class InvalidParameter(WbcError, ValueError):
    """A numeric parameter is out of its valid range, non-finite, or of the wrong shape.

    Attributes:
        name: The parameter's name.
        value: The value that was given.
        reason: What the parameter must satisfy.
    """

    def __init__(self, name: str, value: Any, reason: str) -> None:
        self.name = name
        self.value = value
        self.reason = reason
        super().__init__(f"{name}={_short(value)}: {reason}")


class InvalidGain(InvalidParameter):
    """A gain is of the wrong shape, not symmetric, or not positive (semi)definite."""


class InvalidState(InvalidParameter):
    """A configuration or velocity is of the wrong size or holds NaN/inf."""


class ConfigError(WbcError, ValueError):
    """A configuration file or expression is malformed, names an unknown key, or is unsafe.

    Attributes:
        where: The file and line, or the key, where the problem is.
        key: The offending key ("" when the problem is not one key's).
    """

    def __init__(self, message: str, where: str = "", key: str = "") -> None:
        self.where = where
        self.key = key
        self.message = message
        super().__init__(f"{where}: {message}" if where else message)


class InfeasibleQP(WbcError):
    """A quadratic program has no solution the solver could certify.

    Attributes:
        problem: The problem that failed (inspect it to see which constraint is the cause).
        status: The solver's status string.
    """

    def __init__(self, message: str, problem: Any = None, status: str = "") -> None:
        self.problem = problem
        self.status = status
        super().__init__(message)


class SimulationDiverged(WbcError, FloatingPointError):
    """The simulated state became non-finite or exploded.

    Attributes:
        time: Simulated time at which it happened [s].
        joint: Name of the first joint whose state is bad.
    """

    def __init__(self, time: float, joint: str, detail: str = "") -> None:
        self.time = time
        self.joint = joint
        super().__init__(
            f"simulation diverged at t={time:.4f} s in joint {joint!r}"
            + (f" ({detail})" if detail else "")
        )


class MissingDependency(WbcError, ImportError):
    """An optional dependency of ``wbc`` is not installed.

    Attributes:
        package: The Python package that failed to import (``"meshcat"``, ``"dask"``, ...).
        extra: The ``wbc`` extra that installs it (``"viz"``, ``"plot"``, ``"sweep"``).
    """

    def __init__(self, package: str, extra: str, detail: str = "") -> None:
        self.package = package
        self.extra = extra
        message = f'{package} is required for this feature: pip install "wbc[{extra}]"'
        super().__init__(message + (f" ({detail})" if detail else ""))


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _has_bool(value: Any) -> bool:
    """Whether ``value`` is a bool, a bool array, or a (nested) list holding one."""
    import numpy as np

    if isinstance(value, bool | np.bool_):
        return True
    if isinstance(value, np.ndarray):
        return value.dtype == bool
    if isinstance(value, list | tuple):
        return any(_has_bool(v) for v in value)
    return False


def require_finite(name: str, value: Sequence[float] | Any) -> None:
    """Raise :class:`InvalidParameter` unless every entry of ``value`` is finite.

    Args:
        name: Name used in the message.
        value: Scalar or array-like.
    """
    import numpy as np

    if _has_bool(value):
        raise InvalidParameter(name, value, "must be numbers, not booleans")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as err:
        raise InvalidParameter(name, value, "must be numbers") from err
    if not np.all(np.isfinite(arr)):
        raise InvalidParameter(name, value, "must be finite (no NaN or inf)")


def require_number(name: str, value: Any) -> float:
    """Return ``float(value)`` if it is a finite real number (not a bool), else raise.

    Raises:
        InvalidParameter: Not a number, a bool, NaN or infinite.
    """
    if type(value) is float and math.isfinite(value):  # the common case, called every tick
        return value
    if isinstance(value, bool | str | bytes):
        raise InvalidParameter(name, value, "must be a number")
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError) as err:
        raise InvalidParameter(name, value, "must be a number") from err
    if not math.isfinite(x):
        raise InvalidParameter(name, value, "must be finite (no NaN or inf)")
    return x


def require_integer(name: str, value: Any, *, low: int | None = None) -> int:
    """Return ``int(value)`` if it is an integer (not a bool, not a float) >= ``low``.

    Raises:
        InvalidParameter: Not an integer, a bool, or below ``low``.
    """
    import numpy as np

    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise InvalidParameter(name, value, "must be an integer")
    if low is not None and value < low:
        raise InvalidParameter(name, value, f"must be an integer >= {low}")
    return int(value)


def require_seed(name: str, value: Any) -> int | None:
    """A random seed: None, or an integer >= 0 (what numpy's generators accept).

    Raises:
        InvalidParameter: Negative, not an integer, or a bool.
    """
    return None if value is None else require_integer(name, value, low=0)


def require_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Return ``float(value)`` if it is finite and positive, else raise InvalidParameter.

    Args:
        name: Name used in the message.
        value: The scalar to check.
        allow_zero: Accept zero as well.
    """
    x = require_number(name, value)
    if x < 0 or (x == 0 and not allow_zero):
        raise InvalidParameter(name, value, "must be >= 0" if allow_zero else "must be > 0")
    return x


class ConvergenceError(WbcError, ArithmeticError):
    """An iterative computation (inverse kinematics, fitting) did not converge.

    Attributes:
        residual: The residual norm reached.
        iterations: The number of iterations done.
    """

    def __init__(self, message: str, residual: float, iterations: int) -> None:
        self.residual = residual
        self.iterations = iterations
        super().__init__(f"{message} (residual {residual:.3g} after {iterations} iterations)")
