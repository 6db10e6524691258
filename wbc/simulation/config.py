"""Simulations described in TOML files.

Example (every numeric value may also be a string holding an expression of the constants,
see :mod:`wbc.simulation.expressions`)::

    [constants]
    push_force = 40.0
    push_time = "0.5 + 0.1"          # constants may use earlier constants

    [robot]
    name = "icub"                     # registry name (see wbc.list_robots())
    locked_joints = []                # optional: extra joints locked at q0

    [simulation]
    dt = 1e-3                         # [s]
    substeps = 1
    contact_model = "frictional"      # none | rigid | frictional
    contacts = ["l_sole", "r_sole"]   # optional, default all declared
    gravity = [0, 0, -9.81]           # optional [m/s²]

    [initial_state]
    configuration = "q0"              # q0 | q0_left_foot | q0_right_foot | nq numbers
    velocity = [...]                  # optional, nv numbers
    seed = 1                          # optional random joint perturbation (Simulator.reset)

    [[push]]
    frame = "root_link"
    force = [0, "push_force", 0]      # [N], world axes
    torque = [0, 0, 0]                # optional [N·m]
    start = "push_time"               # [s]
    duration = 0.1                    # [s]

Unknown tables or keys raise :class:`~wbc.exceptions.ConfigError` naming the key and the
valid keys; errors in ``[constants]`` name the line of the file.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ConfigError
from .expressions import evaluate
from .simulator import Simulator

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

TABLES = {
    "constants": None,
    "robot": ("name", "locked_joints"),
    "simulation": ("dt", "substeps", "contact_model", "contacts", "gravity", "max_velocity"),
    "initial_state": ("configuration", "velocity", "seed"),
    "push": ("frame", "force", "torque", "start", "duration"),
}
_HEADER = re.compile(r"^\s*\[\[?\s*([A-Za-z0-9_.\-]+)\s*\]\]?")
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-]+|\"[^\"]*\")\s*=")


def _line_of(text: str, table: str, key: str) -> int | None:
    """1-based line of ``key = ...`` inside ``[table]`` in TOML ``text`` (None if not found)."""
    current = ""
    for number, line in enumerate(text.splitlines(), start=1):
        header = _HEADER.match(line)
        if header:
            current = header.group(1)
            continue
        match = _KEY.match(line)
        if match and current == table and match.group(1).strip('"') == key:
            return number
    return None


class _Context:
    def __init__(self, path: Path, text: str, constants: dict[str, float]) -> None:
        self.path = path
        self.text = text
        self.constants = constants

    def where(self, table: str, key: str) -> str:
        line = _line_of(self.text, table, key)
        return f"{self.path}:{line}" if line else f"{self.path} [{table}] {key}"

    def number(self, table: str, key: str, value: Any) -> float:
        if isinstance(value, bool):
            raise ConfigError(f"{key} must be a number, not {value!r}", self.where(table, key))
        if isinstance(value, (int, float)):
            return float(value)
        if isinstance(value, str):
            return evaluate(value, self.constants, self.where(table, key))
        raise ConfigError(f"{key} must be a number or an expression", self.where(table, key))

    def vector(self, table: str, key: str, value: Any) -> np.ndarray:
        if not isinstance(value, list):
            raise ConfigError(f"{key} must be a list of numbers", self.where(table, key))
        return np.array([self.number(table, key, x) for x in value], dtype=float)


def _check_keys(ctx: _Context, table: str, content: dict[str, Any]) -> None:
    valid = TABLES[table] or ()
    for key in content:
        if key not in valid:
            raise ConfigError(
                f"unknown key {key!r} in [{table}]; valid keys: {list(valid)}",
                ctx.where(table, key),
            )


def read_constants(path: Path, text: str, table: dict[str, Any]) -> dict[str, float]:
    """Evaluate the ``[constants]`` table in order; each may use the ones before it."""
    constants: dict[str, float] = {}
    ctx = _Context(path, text, constants)
    for name, value in table.items():
        if name in ("pi", "e"):
            raise ConfigError(
                f"constant {name!r} cannot be redefined", ctx.where("constants", name)
            )
        constants[name] = ctx.number("constants", name, value)
        if not math.isfinite(constants[name]):
            raise ConfigError(f"constant {name!r} is not finite", ctx.where("constants", name))
    return constants


def load_simulation(path: str | Path) -> Simulator:
    """Build the :class:`~wbc.simulation.simulator.Simulator` a TOML file describes.

    Args:
        path: The TOML file (format in this module's docstring).

    Returns:
        The simulator, reset to the described initial state, with its pushes added.

    Raises:
        ConfigError: Unreadable TOML, unknown table or key, bad or unsafe expression (with
            the file line), a missing robot name.
        WbcError: The simulator's own errors for bad values (ChoiceError for an unknown
            contact model, InvalidParameter, RobotNotFound, FrameNotFound, ...).
    """
    from ..model.loading import load_robot

    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ConfigError(f"cannot read the file: {err}", str(path)) from err
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"invalid TOML: {err}", str(path)) from err
    for table in doc:
        if table not in TABLES:
            raise ConfigError(f"unknown table [{table}]; valid tables: {list(TABLES)}", str(path))
    constants = read_constants(path, text, doc.get("constants", {}))
    ctx = _Context(path, text, constants)
    for table in ("robot", "simulation", "initial_state"):
        if not isinstance(doc.get(table, {}), dict):
            raise ConfigError(f"[{table}] must be a table", str(path))
        _check_keys(ctx, table, doc.get(table, {}))
    pushes = doc.get("push", [])
    if not isinstance(pushes, list):
        raise ConfigError("push must be an array of tables: [[push]]", str(path))
    for push in pushes:
        _check_keys(ctx, "push", push)

    robot_table = doc.get("robot", {})
    if "name" not in robot_table:
        raise ConfigError('[robot] needs a name, e.g. name = "icub"', str(path))
    sim_table = doc.get("simulation", {})
    init = doc.get("initial_state", {})
    robot = load_robot(
        str(robot_table["name"]),
        locked_joints=tuple(robot_table.get("locked_joints", ())),
        geometry=False,
    )
    options: dict[str, Any] = {}
    for key in ("dt", "max_velocity"):
        if key in sim_table:
            options[key] = ctx.number("simulation", key, sim_table[key])
    if "substeps" in sim_table:
        substeps = ctx.number("simulation", "substeps", sim_table["substeps"])
        if substeps != int(substeps):
            raise ConfigError("substeps must be an integer", ctx.where("simulation", "substeps"))
        options["substeps"] = int(substeps)
    if "contact_model" in sim_table:
        options["contact_model"] = str(sim_table["contact_model"])
    if "contacts" in sim_table:
        options["contacts"] = tuple(str(c) for c in sim_table["contacts"])
    if "gravity" in sim_table:
        options["gravity"] = ctx.vector("simulation", "gravity", sim_table["gravity"])
    configuration = init.get("configuration", "q0")
    if isinstance(configuration, str):
        if configuration not in ("q0", "q0_left_foot", "q0_right_foot"):
            raise ConfigError(
                f"configuration {configuration!r}: use 'q0', 'q0_left_foot', "
                "'q0_right_foot' or a list",
                ctx.where("initial_state", "configuration"),
            )
        q0 = getattr(robot, configuration)
        if q0 is None:
            raise ConfigError(
                f"robot {robot.name!r} has no {configuration}",
                ctx.where("initial_state", "configuration"),
            )
    else:
        q0 = ctx.vector("initial_state", "configuration", configuration)
    v0 = ctx.vector("initial_state", "velocity", init["velocity"]) if "velocity" in init else None
    sim = Simulator(robot, q0=q0, v0=v0, **options)
    if "seed" in init:
        sim.reset(seed=int(ctx.number("initial_state", "seed", init["seed"])))
    for push in pushes:
        if "frame" not in push or "force" not in push or "start" not in push:
            raise ConfigError("[[push]] needs frame, force and start", str(path))
        sim.add_push(
            str(push["frame"]),
            ctx.vector("push", "force", push["force"]),
            ctx.vector("push", "torque", push["torque"]) if "torque" in push else None,
            ctx.number("push", "start", push["start"]),
            ctx.number("push", "duration", push.get("duration", 0.1)),
        )
    return sim
