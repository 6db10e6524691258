"""A small safe evaluator for arithmetic expressions in configuration files.

Grammar (a strict subset of Python expressions, parsed with :mod:`ast` and walked by hand,
never ``eval``/``exec``): numbers, ``+ - * /``, ``^`` or ``**`` for powers, unary minus and
plus, parentheses, the constants ``pi`` and ``e``, the functions ``sqrt sin cos tan exp log
abs`` of one argument, and names defined earlier. Anything else (attribute access,
subscripts, lambdas, comprehensions, keywords, other calls or names) is rejected.

Example::

    >>> evaluate("length*pi*radius^2*density", {"length": 1.0, "radius": 0.1, "density": 1e3})
    31.41592653589793
"""

from __future__ import annotations

import ast
import math
from collections.abc import Callable, Mapping

from ..exceptions import ConfigError

FUNCTIONS: dict[str, Callable[[float], float]] = {
    "abs": abs,
    "cos": math.cos,
    "exp": math.exp,
    "log": math.log,
    "sin": math.sin,
    "sqrt": math.sqrt,
    "tan": math.tan,
}
CONSTANTS = {"e": math.e, "pi": math.pi}
MAX_LENGTH = 1000

_BINARY: dict[type, Callable[[float, float], float]] = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}


def evaluate(expression: str, names: Mapping[str, float] | None = None, where: str = "") -> float:
    """Evaluate an arithmetic ``expression`` with the given ``names``.

    Args:
        expression: The text, e.g. ``"2*pi*sqrt(l/g)"``.
        names: Values of the names the expression may use (earlier constants).
        where: Location for error messages (file and line).

    Returns:
        The value as a float.

    Raises:
        ConfigError: Syntax error, a construct outside the grammar, an unknown name or
            function, or an arithmetic error (division by zero, overflow, domain error).
    """
    names = dict(names or {})
    if not isinstance(expression, str) or len(expression) > MAX_LENGTH:
        raise ConfigError(
            f"an expression must be a string of at most {MAX_LENGTH} characters", where
        )
    text = expression.replace("^", "**")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as err:
        raise ConfigError(f"cannot parse expression {expression!r}: {err.msg}", where) from None
    except (RecursionError, MemoryError, ValueError) as err:
        raise ConfigError(f"cannot parse expression {expression!r}: {err}", where) from None
    try:
        value = _eval(tree.body, names, expression, where)
    except ConfigError:
        raise
    except RecursionError:
        raise ConfigError(f"expression {expression!r} is nested too deeply", where) from None
    except (ZeroDivisionError, OverflowError, ValueError) as err:
        raise ConfigError(f"cannot evaluate {expression!r}: {err}", where) from None
    if isinstance(value, complex):
        raise ConfigError(f"{expression!r} has a complex value", where)
    return float(value)


def _eval(node: ast.AST, names: Mapping[str, float], expression: str, where: str) -> float:
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            raise ConfigError(f"only numbers are allowed, not {node.value!r}", where)
        return float(node.value)
    if isinstance(node, ast.Name):
        if node.id in names:
            return float(names[node.id])
        if node.id in CONSTANTS:
            return CONSTANTS[node.id]
        known = sorted({*names, *CONSTANTS})
        raise ConfigError(f"unknown name {node.id!r} in {expression!r}; known: {known}", where)
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        left = _eval(node.left, names, expression, where)
        right = _eval(node.right, names, expression, where)
        return _BINARY[type(node.op)](left, right)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        operand = _eval(node.operand, names, expression, where)
        return -operand if isinstance(node.op, ast.USub) else operand
    if isinstance(node, ast.Call):
        func = node.func.id if isinstance(node.func, ast.Name) else None
        if func not in FUNCTIONS or node.keywords or len(node.args) != 1:
            shown = func if func is not None else ast.dump(node.func)[:40]
            raise ConfigError(
                f"call of {shown!r} not allowed in {expression!r}; functions of one argument: "
                f"{sorted(FUNCTIONS)}",
                where,
            )
        return float(FUNCTIONS[func](_eval(node.args[0], names, expression, where)))
    raise ConfigError(
        f"{type(node).__name__} not allowed in {expression!r}: use numbers, + - * / ^, "
        "parentheses, pi, e, earlier constants and " + ", ".join(sorted(FUNCTIONS)),
        where,
    )
