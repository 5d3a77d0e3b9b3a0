"""Tracking loops: a task-space controller closed on a humanoid, kinematically or physically.

The flow's last stretch (DESIGN: controller -> task-space references -> prioritized
IK / whole-body QP -> plant). A **policy** (:class:`TaskPolicy`) maps the measured task
state ``x = [p, ṗ]`` (stacked frame positions, metres, and velocities) to a
:class:`TaskReference`: a reference over its own control period, the zero-order hold of a
double integrator (eq. 46), with the impedance that tracks it (stiffness ``K_p`` 1/s²,
damping ``K_d`` 1/s, full matrices). Policies:

- :class:`LearnedImpedance`: an LQT solution (chapter 4.1, eq. 53-57) as impedance: its
  time-varying gains ``K_t = [K_p, K_d]`` set the task's stiffness and damping, its optimal
  commands the feed-forward (Fig. 12-13: stiff where the demonstrations agreed);
- :class:`MPCPolicy`: a task-space MPC replanned from the measured state;
- :class:`TrajectoryPolicy`: a sampled path with fixed gains (an approach);
- :class:`PolicySequence`: phases one after another.

Two loops close a policy on a robot, with one result type (:class:`LoopRun`):

- :class:`KinematicLoop`: policy -> strict IK (:mod:`occtrl.ik`) -> integration of q;
- :class:`PhysicalLoop`: policy -> whole-body inverse dynamics (:mod:`occtrl.inverse_dynamics`)
  -> MuJoCo plant (:mod:`occtrl.sim`) at 1 kHz, pushes and falls included.

:mod:`~occtrl.loops.tracking_metrics` measures runs (tracking RMS, push response, recovery,
joint-limit margins, drift). This package sits above control, ik, inverse_dynamics and sim
and below the problems.

Example::

    sol = oc.control.lqt(oc.control.Integrator(2, 2, dt), ref, R=1e-3, x0=x0)
    impedance = LearnedImpedance(sol, TaskMap(centre, [[0, 0], [-1, 0], [0, 1]], scale))
    loop = PhysicalLoop(plant, wbc, [hand])          # hand: AccelerationTask(FrameTask(..., mask="position"))
    run, _ = loop.run(impedance, duration=impedance.duration, pushes=[Push("right_hand", [0, 0, 1.0], 0.1, 2.0)])
    tracking_rms(run), run.trajectory.fell
"""

from ..robots.joint_friction import JointFriction
from .frame_points import FramePoints
from .kinematic_loop import KinematicLoop
from .learned_impedance import LearnedImpedance
from .loop_run import LoopRun
from .mpc_policy import MPCPolicy
from .physical_loop import LoopSnapshot, PhysicalLoop, TrackingController
from .policy_sequence import PolicySequence
from .task_inertia import contact_inverse_inertia
from .task_map import TaskMap
from .task_policy import TaskPolicy
from .task_reference import TaskReference
from .tracking_metrics import PushResponse, frame_drift, joint_limit_margins, push_response, recovery_time, rms, tracking_rms
from .trajectory_policy import TrajectoryPolicy

__all__ = [
    "FramePoints",
    "JointFriction",
    "KinematicLoop",
    "LearnedImpedance",
    "LoopRun",
    "LoopSnapshot",
    "MPCPolicy",
    "PhysicalLoop",
    "PolicySequence",
    "PushResponse",
    "TaskMap",
    "TaskPolicy",
    "TaskReference",
    "TrackingController",
    "TrajectoryPolicy",
    "contact_inverse_inertia",
    "frame_drift",
    "joint_limit_margins",
    "push_response",
    "recovery_time",
    "rms",
    "tracking_rms",
]
