"""Whole-body inverse dynamics as a strict hierarchy of QPs: the dynamic twin of occtrl.ik.

Notation (SI units): nq, nv configuration and velocity dimensions of a floating-base robot,
na = nv - 6 actuated joints, ``S = [0 | I]`` (na, nv) the actuation matrix; state
``q`` (nq,), ``v`` (nv,) in Pinocchio's coordinates; ``v̇`` (nv,) the joint accelerations;
``f`` the contact wrenches (6 per active sole: force, then torque about the foot frame's
origin, in the foot frame's axes); ``τ`` (na,) the joint torques; ``M(q)``, ``h(q, v)`` the
joint-space inertia and nonlinear effects; ``J_c`` the stacked LOCAL Jacobians of the
active soles; ``K_p``, ``K_d`` a task's stiffness (1/s²) and damping (1/s).

Each step solves, level by level and strictly (a lower level never changes what a higher
level achieved), the tasks ``J v̇ = ẍ_ref + K_d (ẋ_ref - ẋ) + K_p (x_ref - x) - J̇v`` (the
tasks of :mod:`occtrl.ik.tasks` in :class:`AccelerationTask`), under constraints that hold
at every level: ``M v̇ + h = Sᵀ τ + J_cᵀ f``, rigid soles ``J_c v̇ + J̇_c v = 0`` (optional
Baumgarte stabilization), each sole's contact wrench cone (friction pyramid, centre of
pressure in the rectangle, yaw torque: :func:`contact_wrench_cone`), torque limits and
joint limits in acceleration form. The engine is :mod:`occtrl.qp` (its strict hierarchy
solver); :class:`InverseDynamics` is the problem, :class:`InverseDynamicsWorkspace` what it
keeps between steps, :class:`InverseDynamicsInfo` the immutable report of a step, as
:mod:`occtrl.ik` does. The sole geometry is data (:class:`SoleContact`, e.g. from a plant's
sole rectangles); this package knows robots, ik tasks and qp, never the simulator.

API (stable)::

    from occtrl.ik import ComTask, FrameTask, PostureTask
    from occtrl.inverse_dynamics import AccelerationTask, InverseDynamics, SoleContact

    soles = [SoleContact.from_sole(s, friction=0.5) for s in plant.plant_model.soles]
    com = AccelerationTask(ComTask(robot), stiffness=100.0)             # K_d = 2 sqrt(K_p)
    hand = AccelerationTask(FrameTask(robot, "right_hand", mask="position"), stiffness=100.0)
    posture = AccelerationTask(PostureTask(robot, plant.q0), stiffness=100.0)
    wbc = InverseDynamics(robot, soles, [[com], [hand], [posture]])

    tau, info = wbc.step(q, v)          # or, as a controller of occtrl.sim.run:
    tau = wbc(t, x)                     # x = [q, v]; the report in wbc.info

    hand.set_reference(target=p, velocity=dp, acceleration=ddp)   # (3,) each, world frame
    hand.set_gains(K_p, K_d)            # scalars, (dim,) or full (dim, dim), any time
    wbc.set_contact("left_foot", False) # a sole leaves the ground (its wrench is zero)

``info`` holds ``tau``, ``dv``, ``wrenches`` (world, as the plant's ``sole_wrenches``),
``local_wrenches``, per-level ``residuals`` and ``relaxed`` flags, ``hard_relaxed``,
``dynamics_residual``, ``status``, ``route``, ``solve_time`` and ``step_time``.

Routes and formulations: a closed form answers while every level above the last is
achievable (:func:`solve_pinned_closed_form`: the contact and base-dynamics equalities
eliminated by an orthonormal nullspace basis, 32 variables on Talos, an active set of the
inequality rows); otherwise the strict hierarchy of QPs of :func:`occtrl.qp.solve_hierarchy`
on ``formulation=`` ``"nullspace"`` (default; the same 32 variables, no equality),
``"reduced"`` (v̇, f) or ``"full"`` (v̇, f, τ), the same answer; a degenerate lower level
that the dual active set declares infeasible is solved by a primal active set
(:func:`solve_primal_cascade`). Measured in ``scripts/bench_wbc.py`` (CPU per step, Talos,
pushed): closed form 0.48 ms, QPs on the nullspace 1.4 ms, on (v̇, f) 2.5 ms, on (v̇, f, τ)
6.7 ms: fewer variables and no equality rows for the dense dual active set.
"""

from .acceleration_task import AccelerationTask, critical_damping
from .centroidal_momentum_task import CentroidalMomentumTask
from .dynamics_state import DynamicsState
from .formulation import Formulation, SingularContactError
from .full_formulation import FullFormulation
from .inverse_dynamics import FORMULATIONS, RELAX_ORDER, SOLVERS, InverseDynamics
from .inverse_dynamics_info import InverseDynamicsInfo
from .inverse_dynamics_workspace import InverseDynamicsWorkspace
from .joint_acceleration_bounds import joint_acceleration_bounds
from .nullspace_formulation import NullspaceFormulation
from .pinned_closed_form import solve_pinned_closed_form
from .primal_cascade import solve_primal_cascade
from .reduced_formulation import ReducedFormulation
from .sole_contact import SoleContact
from .step_data import StepData
from .wrench_cone import contact_wrench_cone

__all__ = [
    "FORMULATIONS",
    "RELAX_ORDER",
    "SOLVERS",
    "AccelerationTask",
    "CentroidalMomentumTask",
    "DynamicsState",
    "Formulation",
    "FullFormulation",
    "InverseDynamics",
    "InverseDynamicsInfo",
    "InverseDynamicsWorkspace",
    "NullspaceFormulation",
    "ReducedFormulation",
    "SingularContactError",
    "SoleContact",
    "StepData",
    "contact_wrench_cone",
    "critical_damping",
    "joint_acceleration_bounds",
    "solve_pinned_closed_form",
    "solve_primal_cascade",
]
