"""Hold iCub standing on both feet with gravity compensation and joint PD, in simulation."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

import wbc
from wbc.simulation import Simulator, run


class StandingController:
    """Joint PD to a posture plus gravity compensation with the weight shared by the feet.

    τ = Kp (q_ref − q) − Kd q̇ + (g(q) − Σ Jᵢᵀ fᵢ)_actuated, where the contact wrenches fᵢ
    (LOCAL_WORLD_ALIGNED at the sole origins) are the minimum-norm solution of the base rows
    of the static equilibrium, g_base(q) = Σ (Jᵢ)_baseᵀ fᵢ. The gains are scaled by the joint
    inertia (diagonal of M at q_ref), Kp = ω² M_jj and Kd = 2 ζ ω M_jj, so that light distal
    joints stay stable with a 1 ms zero-order hold.

    Args:
        robot: The robot.
        q_ref: Posture to hold, shape (nq,).
        omega: Closed-loop joint bandwidth ω [rad/s].
        zeta: Damping ratio ζ [-].
        contacts: Names of the supporting contacts.
    """

    def __init__(
        self,
        robot: wbc.Robot,
        q_ref: np.ndarray,
        omega: float = 10.0,
        zeta: float = 1.0,
        contacts: Sequence[str] = ("l_sole", "r_sole"),
    ) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.q_ref = robot.joint_positions(q_ref)
        self.iq = robot.actuated_q
        self.iv = robot.actuated_v
        inertia = np.diag(pin.crba(self.model, self.data, q_ref))[self.iv]
        self.kp = omega**2 * inertia
        self.kd = 2.0 * zeta * omega * inertia
        self.frames = [robot.contact(c).frame_id for c in contacts]
        self.status = "ok"

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Actuator torques, shape (na,) [N·m]."""
        model, data = self.model, self.data
        grav = pin.computeGeneralizedGravity(model, data, q)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jac = np.vstack(
            [pin.getFrameJacobian(model, data, f, pin.LOCAL_WORLD_ALIGNED) for f in self.frames]
        )
        forces = np.linalg.lstsq(jac[:, :6].T, grav[:6], rcond=None)[0]
        tau_g = (grav - jac.T @ forces)[self.iv]
        return self.kp * (self.q_ref - q[self.iq]) - self.kd * v[self.iv] + tau_g


def main(argv: Sequence[str] | None = None) -> dict[str, float]:
    """Run the example; returns the printed figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time [s]")
    parser.add_argument("--seed", type=int, default=None, help="perturb the initial joints")
    parser.add_argument("--viz", action="store_true", help="show the robot in meshcat")
    parser.add_argument("--sim", choices=("rigid", "frictional"), default="frictional")
    parser.add_argument("--plot", default=None, help="write a PNG of CoM, forces and torques")
    args = parser.parse_args(argv)
    if args.plot:
        from wbc.visualization import check_writable

        check_writable(args.plot)
    robot = wbc.load_robot("icub", geometry=args.viz)
    sim = Simulator(robot, dt=1e-3, contact_model=args.sim)
    sim.reset(seed=args.seed)
    controller = StandingController(robot, robot.q0)
    callbacks = []
    if args.viz:
        from wbc.visualization import Viewer

        viewer = Viewer(robot)
        print(f"meshcat viewer: {viewer.url}")
        callbacks.append(
            lambda tick: (
                viewer.display(tick.sim.q, tick.sim.time, contact_forces=tick.sim.contact_wrenches)
                and None
            )
        )
    log = run(sim, controller, args.duration, callbacks=callbacks)
    drift = float(np.linalg.norm(log.com - log.com[0], axis=1).max())
    fz = sum(w[-1, 2] for w in log.wrenches.values())
    weight = robot.mass * float(np.linalg.norm(sim.gravity))
    print(f"contact model: {args.sim}, {args.duration:g} s simulated")
    print(f"max CoM drift: {drift * 1e3:.3f} mm")
    print(f"normal force sum: {fz:.2f} N (weight {weight:.2f} N)")
    if args.plot:
        from wbc.visualization import plot_balance

        plot_balance(
            {
                "time": log.time,
                "com": log.com,
                "com_ref": np.repeat(log.com[:1], len(log.com), axis=0),
                "tau": log.tau,
                "contact_forces": dict(log.wrenches),
            },
            args.plot,
        )
        print(f"plot written to {args.plot}")
    return {"com_drift": drift, "normal_force": float(fz), "weight": weight}


if __name__ == "__main__":
    main()
