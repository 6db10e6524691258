"""Type stubs of the compiled kernels ``_wbc_kernels`` (C++ beside the Python they implement).

``wbc/controllers/momentum_balance_kernel.cpp`` (MomentumBalanceKernel, Code, Law) and
``wbc/simulation/contact_step_kernel.cpp`` (ContactStepKernel); ``wbc/kernels.py`` loads the
module. Arrays are float64 numpy arrays; shapes use nq, nv, na = nv − 6 and the number of
contacts nc of the kernel's robot.
"""

from typing import Any

import numpy as np
import pinocchio as pin

pinocchio_version: str
eigenpy_version: str

class Code(int):
    """Result codes of :meth:`MomentumBalanceKernel.compute` (defined in its C++ only)."""

    OK: Code
    NOT_FOUND: Code
    BAD_DATA: Code
    NON_FINITE: Code
    BAD_STATE: Code
    names: dict[str, Code]
    values: dict[int, Code]

class Law(int):
    """The balancing laws of the compiled tick."""

    classical: Law
    lemma2: Law
    default: Law
    names: dict[str, Law]
    values: dict[int, Law]

class MomentumBalanceKernel:
    """The compiled momentum-balancing tick of ``MomentumBalanceController``."""

    def __init__(
        self, model: pin.Model, frame_ids: np.ndarray, law: int, welded: bool
    ) -> None: ...
    def set_momentum_gains(self, kp: np.ndarray, ki: np.ndarray) -> None: ...
    def set_posture_gains(self, kp: np.ndarray, kd: np.ndarray) -> None: ...
    def set_desired(self, q_desired: np.ndarray, angular_map: np.ndarray) -> None: ...
    def set_numerics(
        self,
        pinv_damping: float,
        infinity: float,
        gn_damping: float,
        gn_converged: float,
        posture_gain: float,
    ) -> None: ...
    def set_reference_limits(
        self,
        q_index: np.ndarray,
        v_index: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        margin: float,
        zone: float,
        floor: float,
        rate: float,
        snap: float,
    ) -> None: ...
    def set_qp(
        self,
        g_local: list[np.ndarray],
        upper: list[np.ndarray],
        torque_limits: np.ndarray,
        regularization: float,
        max_iter: int,
        max_iter_in: int,
        eps_abs: float,
        eps_infeasible: float,
        tolerance: float,
    ) -> None: ...
    def set_active_set(self, enabled: bool, pivot_ratio_min: float) -> None: ...
    def reset_qp(self) -> None: ...
    def set_qp_max_iter(self, max_iter: int) -> None: ...
    def compute(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        x_d: np.ndarray,
        dx_d: np.ndarray,
        ddx_d: np.ndarray,
        out: np.ndarray,
    ) -> int: ...
    def compute_sampled(self, t: float, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> int: ...
    def set_com_reference(self, kind: str, origin: np.ndarray, parameters: np.ndarray) -> None: ...
    def sample_com(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...
    def floor_work(self, q: np.ndarray, v: np.ndarray, active_set: bool) -> None: ...
    def output_size(self) -> int: ...
    def problem(self) -> tuple[np.ndarray, ...]: ...
    def torque_map(self) -> tuple[np.ndarray, np.ndarray]: ...
    def posture_reference(self) -> Any: ...
    def reference_scales(self) -> np.ndarray | None: ...
    def wrench_map(self) -> np.ndarray: ...
    def status_name(self) -> str: ...
    def set_quaternion_tolerance(self, tolerance: float) -> None: ...
    def set_stack(
        self,
        feet: list[pin.SE3],
        tasks: list[tuple[int, np.ndarray, float, int, float, float]],
        rcond: float,
        base_damping: float,
    ) -> None: ...
    def set_task_target(self, k: int, target: pin.SE3, v: np.ndarray, a: np.ndarray) -> None: ...
    def set_task_state(
        self,
        k: int,
        reference: pin.SE3,
        ref_v: np.ndarray,
        ref_a: np.ndarray,
        e: np.ndarray,
        de: np.ndarray,
        last_x: pin.SE3,
        last_v: np.ndarray,
        last_a: np.ndarray,
    ) -> None: ...
    def task_state(self, k: int) -> tuple[Any, ...]: ...
    def set_nominal(self, q_nominal: np.ndarray) -> None: ...
    def set_reference_state(
        self,
        q: np.ndarray,
        v: np.ndarray,
        a: np.ndarray,
        t: float,
        calls: int,
        residual: float,
        target: np.ndarray,
        scales: np.ndarray,
    ) -> None: ...
    def reference_clock(self) -> tuple[float, int, float, np.ndarray]: ...
    def angular_map(self) -> np.ndarray: ...

class ContactStepKernel:
    """One compiled control period of ``wbc.Simulator`` (substeps, contact step, integration)."""

    def __init__(
        self,
        model: pin.Model,
        kind: str,
        h: float,
        substeps: int,
        max_velocity: float,
        n_declared: int,
    ) -> None: ...
    def set_actuation(self, actuated_v: list[int]) -> None: ...
    def set_elastic(
        self,
        elastic_q: list[int],
        elastic_v: list[int],
        stiffness: np.ndarray,
        damping: np.ndarray,
        rest: np.ndarray,
    ) -> None: ...
    def add_weld(self, row: int, joint: int, placement: pin.SE3) -> None: ...
    def set_weld_target(self, k: int, target: pin.SE3) -> None: ...
    def add_sole(
        self, row: int, joint: int, corners: np.ndarray, origin: np.ndarray, friction: float
    ) -> None: ...
    def finalize(
        self,
        kp: float,
        kd: float,
        settings: pin.ADMMSolverSettings,
        prox: pin.ProximalSettings,
        regularization: float,
        penetration_correction: float,
    ) -> None: ...
    def reset(self) -> None: ...
    def advance(
        self,
        q: np.ndarray,
        v: np.ndarray,
        u: np.ndarray,
        q_out: np.ndarray,
        v_out: np.ndarray,
        wrenches_out: np.ndarray,
    ) -> int: ...
    @property
    def timings(self) -> list[float]: ...
    profiling: bool
    @property
    def iterations(self) -> int: ...
    @property
    def converged(self) -> bool: ...
    impulses: np.ndarray
    result: Any
    @property
    def jacobian(self) -> np.ndarray: ...
    @property
    def delassus(self) -> np.ndarray: ...
    @property
    def nq(self) -> int: ...
    @property
    def nv(self) -> int: ...
    @property
    def substeps(self) -> int: ...
    @property
    def h(self) -> float: ...
    @property
    def kind(self) -> str: ...
