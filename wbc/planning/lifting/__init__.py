"""Dynamic lifting: a planar lifter robot, its inverse kinematics and a heating-optimal lift.

After T. Ueno, N. Sunaga, K. Brown, H. Asada, "Mechanism and Control of a Dynamic Lifting
Robot" (ISARC 1996): a robot made of light links with its heavy body (motors included) in the
middle of the chain lifts a load. The legs carry the body, the arms carry the load; timing the
body's motion against the load's lowers the heating of the weakest motors compared with a plain
simultaneous lift. For the default task the optimizer drives the body up hard at the start,
with the arms stretched to the elbow stop (so the elbow carries little torque while the legs
give the load its speed), reaches the knee stop early (straight legs hold the weight with little
knee torque) and then lets the arms finish the lift: both the knee's and the elbow's ∫τ² fall
by 40–60 % (run ``examples/lifter_dynamic_lift.py``).

**The robot** (:func:`lifter_urdf`, shipped as ``urdf/dynamic_lifter.urdf``): planar in the
x–z plane, every joint about +y, gravity −z, fixed to the ground at the ankle (the origin)::

    foot ─ankle→ shank (0.40 m, 2 kg) ─knee→ thigh (0.40 m, 2 kg) ═fixed═ body (30 kg)
         ─shoulder→ upper arm (0.30 m, 2 kg) ─elbow→ forearm (0.30 m, 2 kg) ═fixed═ load (20 kg)

38 kg without the load, 1.40 m tall (the body's box reaches 0.6 m above the hip). The body is a
lumped mass (inertia of a 0.1 m-radius sphere) rigidly fixed to the top of the thigh; the
shoulder joint sits at the body's centroid. The links are uniform rods pointing along +z (legs)
or −z (arms) of their joint frame, so at ``q = 0`` the robot stands straight with the arms
hanging. The load is a lumped mass (0.05 m-radius sphere inertia) at the hand.

**The 4 actuated DoF** are ankle, knee, shoulder, elbow. Two geometric conditions close the
inverse kinematics, so that the body centroid height ``Y`` and the load height ``y`` determine
the joint angles:

* the body centroid stays on the vertical of the ankle (``X = 0``: the legs only push up);
* the load stays on a vertical at a fixed horizontal offset ``d`` from it
  (``x = d``, :attr:`LiftTask.load_offset_x`, default 0: the paper's model, legs and arms on one
  vertical line; in 3-D the load passes between the knees).

Branches: knee in front of the ankle–body line (``q_knee < 0``), elbow in front of the
shoulder–load line (``q_elbow > 0``). Joint angles are measured from the vertical: a link whose
joint-frame direction is ±z points along ``±(sin φ, cos φ)`` in (x, z), ``φ`` the sum of the
angles from the ankle up to it.

**The lift** (:class:`LiftTask`): ``Y`` and ``y`` each go from rest to rest in time ``T``,
each as a piecewise-constant-acceleration profile (:mod:`wbc.planning.trajectories`) on shared
switching times. The motor torques are τ(t) = RNEA(q, q̇, q̈) along the inverse kinematics. The
performance index is the heating of the weakest motor

    PI = max_j w_j ∫₀ᵀ τ_j² dt     [N²·m²·s],

with ``w_j = (τ_max,ref / τ_max,j)²`` by default (the torque-limit ratio squared: the arm motors,
half as strong, count four times). :func:`optimize_lift` minimizes PI with SLSQP in epigraph form
(``min s`` s.t. ``w_j ∫τ_j² ≤ s``) subject to the joint limits, the torque limits, the load
staying above the floor and below the body centroid; the final positions and the end at rest
are met exactly by eliminating two accelerations per profile. It starts from, and compares
with, the *comparison* lift (:func:`comparison_trajectory`): body and load both bang-bang
(``+4Δ/T²`` on the first half, ``−4Δ/T²`` on the second), simultaneously over ``[0, T]``.
"""

from .dimensions import BODY_FRAME, LIFTER_JOINTS, LOAD_FRAME, URDF_FILENAME, LifterDimensions
from .dynamics import LiftEvaluation, compute_joint_torques, default_weights, evaluate_lift
from .kinematics import LifterKinematics, UnreachableTarget
from .optimization import LiftOptimization, optimize_lift
from .playback import ComputedTorqueTracker, Playback, load_position, simulate_playback
from .robot import load_lifter
from .task import LiftTask, LiftTrajectory, check_task, comparison_trajectory
from .urdf import lifter_urdf

__all__ = [
    "BODY_FRAME",
    "LIFTER_JOINTS",
    "LOAD_FRAME",
    "URDF_FILENAME",
    "ComputedTorqueTracker",
    "LiftEvaluation",
    "LiftOptimization",
    "LiftTask",
    "LiftTrajectory",
    "LifterDimensions",
    "LifterKinematics",
    "Playback",
    "UnreachableTarget",
    "check_task",
    "comparison_trajectory",
    "compute_joint_torques",
    "default_weights",
    "evaluate_lift",
    "lifter_urdf",
    "load_lifter",
    "load_position",
    "optimize_lift",
    "simulate_playback",
]
