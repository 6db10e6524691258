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

from pathlib import Path
from typing import Any

from ..validation import Table, read_toml
from .expressions import evaluate
from .simulator import Simulator

TABLES = {
    "constants": None,
    "robot": ("name", "locked_joints"),
    "simulation": ("dt", "substeps", "contact_model", "contacts", "gravity", "max_velocity"),
    "initial_state": ("configuration", "velocity", "seed"),
    "push": ("frame", "force", "torque", "start", "duration"),
}
#: Largest ``substeps`` accepted (h = dt / substeps; more is a typo, not a simulation).
MAX_SUBSTEPS = 10_000


def read_constants(table: Table) -> dict[str, float]:
    """Evaluate the ``[constants]`` table in order; each may use the ones before it."""
    constants: dict[str, float] = {}
    for name in table:
        if name in ("pi", "e"):
            raise table.fail(name, f"constant {name!r} cannot be redefined")
        constants[name] = table.number(name, expression=_evaluator(constants))
    return constants


def _evaluator(constants: dict[str, float]) -> Any:
    return lambda text, where: evaluate(text, constants, where)


def load_simulation(path: str | Path) -> Simulator:
    """Build the :class:`~wbc.simulation.simulator.Simulator` a TOML file describes.

    Args:
        path: The TOML file (format in this module's docstring).

    Returns:
        The simulator, reset to the described initial state, with its pushes added.

    Raises:
        ConfigError: Unreadable or non-UTF-8 file, bad TOML, unknown table or key, a value
            of the wrong type (a number where a list is expected, a non-integer or huge
            ``substeps``, ...), bad or unsafe expression: each names the file, line and key.
        WbcError: The simulator's own errors for bad values (ChoiceError for an unknown
            contact model, InvalidParameter, RobotNotFound, FrameNotFound, ...).
    """
    from ..model.loading import load_robot

    doc = read_toml(path)
    for table in doc:
        if table not in TABLES:
            raise doc.fail(table, f"unknown table [{table}]; valid tables: {list(TABLES)}")
    constants = read_constants(doc.table("constants"))
    expr = _evaluator(constants)
    robot_table, sim_table, init = (
        doc.table(name) for name in ("robot", "simulation", "initial_state")
    )
    pushes = doc.tables("push")
    for table in (robot_table, sim_table, init, *pushes):
        name = next(p for p in table.path if isinstance(p, str))
        table.check_keys(TABLES[name] or ())
    if "name" not in robot_table:
        raise robot_table.fail("name", 'the robot needs a name, e.g. name = "icub"')
    robot = load_robot(
        robot_table.string("name"),
        locked_joints=robot_table.strings("locked_joints", ()),
        geometry=False,
    )
    options: dict[str, Any] = {}
    for key in ("dt", "max_velocity"):
        if key in sim_table:
            options[key] = sim_table.number(key, low=0.0, strict=True, expression=expr)
    if "substeps" in sim_table:
        options["substeps"] = sim_table.integer(
            "substeps", low=1, high=MAX_SUBSTEPS, expression=expr
        )
    if "contact_model" in sim_table:
        options["contact_model"] = sim_table.string("contact_model")
    if "contacts" in sim_table:
        options["contacts"] = sim_table.strings("contacts")
    if "gravity" in sim_table:
        options["gravity"] = sim_table.numbers("gravity", length=3, expression=expr)
    configuration = init.raw("configuration", "q0")
    if isinstance(configuration, str):
        if configuration not in ("q0", "q0_left_foot", "q0_right_foot"):
            raise init.error(
                "configuration", "'q0', 'q0_left_foot', 'q0_right_foot' or a list", configuration
            )
        q0 = getattr(robot, configuration)
        if q0 is None:
            raise init.fail("configuration", f"robot {robot.name!r} has no {configuration}")
    else:
        q0 = init.numbers("configuration", length=robot.nq, expression=expr)
    v0 = init.numbers("velocity", length=robot.nv, expression=expr) if "velocity" in init else None
    sim = Simulator(robot, q0=q0, v0=v0, **options)
    if "seed" in init:
        sim.reset(seed=init.integer("seed", low=0, expression=expr))
    for push in pushes:
        push.check_keys(TABLES["push"] or (), required=("frame", "force", "start"))
        torque = push.numbers("torque", length=3, expression=expr) if "torque" in push else None
        sim.add_push(
            push.string("frame"),
            push.numbers("force", length=3, expression=expr),
            torque,
            push.number("start", low=0.0, expression=expr),
            push.number("duration", 0.1, low=0.0, strict=True, expression=expr),
        )
    return sim
