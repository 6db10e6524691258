"""Small robots for the simulator tests, built from URDF text."""

from __future__ import annotations

import numpy as np
import pytest

import wbc
from wbc.model import ContactSpec, build_robot
from wbc.model.elastic import WBC_URDF_NAMESPACE


def _link(name: str, mass: float, length: float) -> str:
    """A link whose point-like mass sits at z = -length in its joint frame (a pendulum bob)."""
    i = 1e-6 * mass
    return (
        f'<link name="{name}"><inertial><origin xyz="0 0 {-length}"/><mass value="{mass}"/>'
        f'<inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    )


def chain_urdf(
    masses: list[float],
    lengths: list[float],
    stiffness: list[float] | None,
    damping: float = 0.0,
    effort: float = 50.0,
) -> str:
    """Planar chain of revolute joints about y hanging along −z; elastic if stiffness given."""
    parts = [f'<robot name="chain" xmlns:wbc="{WBC_URDF_NAMESPACE}">', '<link name="base"/>']
    parent, offset = "base", 0.0
    for k, (m, ell) in enumerate(zip(masses, lengths, strict=True)):
        name = f"link{k + 1}"
        parts.append(_link(name, m, ell))
        parts.append(
            f'<joint name="j{k + 1}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{name}"/><origin xyz="0 0 {-offset}"/><axis xyz="0 1 0"/>'
            f'<limit lower="-10" upper="10" effort="{effort}" velocity="100"/></joint>'
        )
        parent, offset = name, ell
    if stiffness is not None:
        for k, s in enumerate(stiffness):
            parts.append(f'<wbc:elastic joint="j{k + 1}" stiffness="{s}" damping="{damping}"/>')
    parts.append("</robot>")
    return "".join(parts)


@pytest.fixture
def make_chain():
    """Factory: fixed-base chain robot (see :func:`chain_urdf`)."""

    def factory(masses, lengths, stiffness=None, damping=0.0, effort=50.0, name="chain"):
        urdf = chain_urdf(list(masses), list(lengths), stiffness, damping, effort)
        return build_robot(urdf, name=name, floating_base=False, geometry=False)

    return factory


BOX_HALF = 0.05


def box_urdf(mass: float) -> str:
    """A cube of side 0.1 m with a 'bottom' frame at the centre of its lower face."""
    i = mass * (2 * BOX_HALF) ** 2 / 6
    return (
        f'<robot name="box"><link name="body"><inertial><mass value="{mass:g}"/>'
        f'<inertia ixx="{i:g}" iyy="{i:g}" izz="{i:g}" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        '<link name="bottom"/><joint name="bottom_joint" type="fixed"><parent link="body"/>'
        f'<child link="bottom"/><origin xyz="0 0 {-BOX_HALF:g}"/></joint></robot>'
    )


@pytest.fixture
def make_box():
    """Factory: a free-flying cube with one declared contact "bottom" (friction mu)."""

    def factory(mass=2.0, mu=0.5):
        spec = ContactSpec(
            name="bottom",
            frame="bottom",
            x=(-BOX_HALF, BOX_HALF),
            y=(-BOX_HALF, BOX_HALF),
            friction=mu,
            torsional_friction=0.01,
        )
        robot = build_robot(
            box_urdf(mass), name="box", floating_base=True, contacts=[spec], geometry=False
        )
        q0 = robot.q0.copy()
        q0[:7] = [0, 0, BOX_HALF, 0, 0, 0, 1]
        return robot, q0

    return factory


@pytest.fixture(scope="session")
def icub():
    return wbc.load_robot("icub", geometry=False)


def energy(robot, q, v, gravity=None) -> float:
    """Kinetic + gravity potential + spring energy [J] with Pinocchio (original model)."""
    import pinocchio as pin

    model = robot.model
    data = model.createData()
    kinetic = pin.computeKineticEnergy(model, data, q, v)
    com = pin.centerOfMass(model, data, q)
    g = robot.gravity if gravity is None else np.asarray(gravity)
    potential = -robot.mass * float(g @ com)
    spring = 0.5 * float(np.sum(robot.stiffness * (q[robot.elastic_q] - robot.rest) ** 2))
    return float(kinetic + potential + spring)
