"""The rows of the IK's plain frame and centre-of-mass tasks in C, read from Pinocchio's data.

An IK step linearises every task at q. For a frame task that costs a Jacobian copy, two
3 x 3 by 3 x nv products, a rotation error, ``log3`` and ``Jlog3``: some ten Python calls of a
microsecond each, per frame and step, for well under a microsecond of arithmetic. Here one
call writes the rows of all of them, straight from the buffers that ``computeJointJacobians``
and ``updateFramePlacements`` fill (``data.J``, ``data.oMf``, ``data.Jcom``, ``data.com``: their
addresses do not change while the ``Data`` lives):

- frame Jacobian in world-aligned axes at the frame's origin, on the columns that move it
  (Pinocchio's ``getFrameJacobian`` with ``LOCAL_WORLD_ALIGNED``): ``[v + w x p; w]`` from
  the world-frame joint Jacobian columns ``[v; w]``;
- position rows (kind 1): ``A = J_v[rows]``, ``b = gain (p* - p)[rows]``;
- pose rows (kind 2, :func:`~occtrl.ik.tasks.frame_task.pose_error_jacobian`):
  ``A = [J_v; Jlog3(R*' R) R' J_w]``, ``b = -gain [p - p*, log3(R*' R)]``;
- centre-of-mass rows (kind 3): ``A = J_com[rows]``, ``b = gain (c* - c)[rows]``;

and, for the hold check of the top level, the errors ``e`` themselves and the largest miss
of the step's aim. ``log3`` and ``Jlog3``
are Pinocchio's (``spatial/log.hxx`` of pinocchio 3/4: the rotation renormalized first, the
antisymmetric formula with its Taylor series below ``eps^(1/3)``, the three-axis formula
near pi; ``Jlog3`` with its series below ``eps^(1/4)``), checked against ``pinocchio.log3``
and ``pinocchio.Jlog3`` by the self-test (:mod:`occtrl.ik.frame_rows`, which loads the
kernel and holds the numpy code that runs without a compiler).
"""

from __future__ import annotations

import ctypes

import numpy as np

C_SOURCE = r"""
#include <float.h>
#include <math.h>
#include <string.h>

typedef struct {
    int kind;             /* 1 position rows of a frame, 2 its pose, 3 centre-of-mass rows */
    int nrows;            /* rows written (kind 2: 6) */
    int rows[3];          /* kinds 1, 3: which of x, y, z, in order */
    int ncols;            /* kinds 1, 2: the columns of data.J that move the frame */
    const int *cols;
    const double *p, *R;  /* frame translation (3), rotation (3 x 3, column-major); kind 3: com, Jcom (3 x nv, column-major) */
    const double *pt, *Rt;  /* target position (3), rotation (3 x 3, row-major) */
    double gain;
    double *A, *b;        /* rows (nrows x nv, row-major), right-hand sides (nrows) */
    double *e;            /* the error (nrows) for occtrl_frame_errors, or NULL */
    const double *e0;     /* with e: the error at the step's start (nrows) */
} frame_slot;

typedef struct {
    int nv, n;
    const double *J;      /* data.J: world-frame joint Jacobians (6 x nv, column-major) */
    frame_slot *slot;
} frame_args;

#define RC(R, i, j) ((R)[(i) + 3 * (j)])  /* column-major 3 x 3 */

/* pinocchio::internal::compute_theta_axis<i0> (theta near pi) on the row-major R */
static void theta_axis(int i0, double val, const double *R, double *angle, double *axis) {
    const double eps = DBL_EPSILON;
    const int i1 = (i0 + 1) % 3, i2 = (i0 + 2) % 3;
    const double s = sqrt(val + eps + eps * eps) * (R[3 * i2 + i1] >= R[3 * i1 + i2] ? 1.0 : -1.0);
    axis[i0] = s / 2.0;
    axis[i1] = 1.0 / (2.0 * s) * (R[3 * i1 + i0] + R[3 * i0 + i1]);
    axis[i2] = 1.0 / (2.0 * s) * (R[3 * i2 + i0] + R[3 * i0 + i2]);
    const double w = 1.0 / (2.0 * s) * (R[3 * i2 + i1] - R[3 * i1 + i2]);
    const double nrm = sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    *angle = 2.0 * atan2(nrm, w);
    for (int k = 0; k < 3; ++k) axis[k] /= nrm;
}

/* pinocchio::log3 of the row-major rotation R0: the rotation vector w and its angle theta */
static void log3(const double *R0, double *w, double *theta) {
    const double eps = DBL_EPSILON, prec = cbrt(DBL_EPSILON);
    double R[9], c0[3], c1[3], c2[3];
    for (int i = 0; i < 3; ++i) { c0[i] = R0[3 * i]; c1[i] = R0[3 * i + 1]; }
    const double n0 = sqrt(c0[0] * c0[0] + c0[1] * c0[1] + c0[2] * c0[2]);
    const double n1 = sqrt(c1[0] * c1[0] + c1[1] * c1[1] + c1[2] * c1[2]);
    for (int i = 0; i < 3; ++i) { c0[i] /= n0; c1[i] /= n1; }  /* renormalize_rotation_matrix */
    c2[0] = c0[1] * c1[2] - c0[2] * c1[1]; c2[1] = c0[2] * c1[0] - c0[0] * c1[2]; c2[2] = c0[0] * c1[1] - c0[1] * c1[0];
    c0[0] = c1[1] * c2[2] - c1[2] * c2[1]; c0[1] = c1[2] * c2[0] - c1[0] * c2[2]; c0[2] = c1[0] * c2[1] - c1[1] * c2[0];
    for (int i = 0; i < 3; ++i) { R[3 * i] = c0[i]; R[3 * i + 1] = c1[i]; R[3 * i + 2] = c2[i]; }
    const double tr = R[0] + R[4] + R[8], cosv = (tr - 1.0) / 2.0;
    if (cosv >= -1.0 + prec) {
        const double acos_exp = sqrt(2.0 * (1.0 - cosv) + eps * eps);
        const double th = tr <= 3.0 - prec ? acos(cosv) : acos_exp;
        const double a0 = 0.5 * (R[7] - R[5]), a1 = 0.5 * (R[2] - R[6]), a2 = 0.5 * (R[3] - R[1]);
        const double nsq = a0 * a0 + a1 * a1 + a2 * a2;
        const double t = th >= prec ? th / sin(th) : 1.0 + nsq / 6.0 + nsq * nsq * 3.0 / 40.0;
        w[0] = t * a0; w[1] = t * a1; w[2] = t * a2;
        *theta = th;
        return;
    }
    double val[3], ax[3], th;  /* near pi: the axis from the largest diagonal entry */
    for (int k = 0; k < 3; ++k) val[k] = 2.0 * R[4 * k] - tr + 1.0;
    const int k = val[0] >= val[1] ? (val[0] >= val[2] ? 0 : 2) : (val[1] >= val[2] ? 1 : 2);
    theta_axis(k, val[k], R, &th, ax);
    for (int i = 0; i < 3; ++i) w[i] = th * ax[i];
    *theta = th;
}

/* pinocchio::Jlog3(theta, w): row-major 3 x 3 */
static void jlog3(double theta, const double *w, double *J) {
    const double prec = pow(DBL_EPSILON, 0.25);
    const double st = sin(theta), ct = cos(theta), st_1mct = st / (1.0 - ct);
    const double alpha = theta < prec ? 1.0 / 12.0 + theta * theta / 720.0 : 1.0 / (theta * theta) - st_1mct / (2.0 * theta);
    const double diag = theta < prec ? 0.5 * (2.0 - theta * theta / 6.0) : 0.5 * (theta * st_1mct);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) J[3 * i + j] = alpha * w[i] * w[j] + (i == j ? diag : 0.0);
    J[1] -= 0.5 * w[2]; J[2] += 0.5 * w[1]; J[3] += 0.5 * w[2];
    J[5] -= 0.5 * w[0]; J[6] -= 0.5 * w[1]; J[7] += 0.5 * w[0];
}

/* R_err = Rt' R (row-major), Rt row-major, R column-major */
static void rotation_error(const double *Rt, const double *R, double *E) {
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) E[3 * i + j] = Rt[i] * RC(R, 0, j) + Rt[3 + i] * RC(R, 1, j) + Rt[6 + i] * RC(R, 2, j);
}

static void slot_rows(const frame_args *a, const frame_slot *s) {
    const int nv = a->nv;
    const double *p = s->p, *pt = s->pt, g = s->gain;
    if (s->kind == 3) {
        for (int r = 0; r < s->nrows; ++r) {
            const int i = s->rows[r];
            double *Ar = s->A + r * nv;
            for (int c = 0; c < nv; ++c) Ar[c] = s->R[i + 3 * c];
            s->b[r] = g * (pt[i] - p[i]);
        }
        return;
    }
    memset(s->A, 0, sizeof(double) * s->nrows * nv);
    if (s->kind == 1) {
        for (int q = 0; q < s->ncols; ++q) {
            const int c = s->cols[q];
            const double *v = a->J + 6 * c, *w = v + 3;
            const double lin[3] = {v[0] + w[1] * p[2] - w[2] * p[1], v[1] + w[2] * p[0] - w[0] * p[2], v[2] + w[0] * p[1] - w[1] * p[0]};
            for (int r = 0; r < s->nrows; ++r) s->A[r * nv + c] = lin[s->rows[r]];
        }
        for (int r = 0; r < s->nrows; ++r) s->b[r] = g * (pt[s->rows[r]] - p[s->rows[r]]);
        return;
    }
    double E[9], le[3], th, Jl[9], M[9];
    rotation_error(s->Rt, s->R, E);
    log3(E, le, &th);
    jlog3(th, le, Jl);
    for (int i = 0; i < 3; ++i)  /* M = Jlog3 R' (world angular velocity -> error rate) */
        for (int j = 0; j < 3; ++j) M[3 * i + j] = Jl[3 * i] * RC(s->R, j, 0) + Jl[3 * i + 1] * RC(s->R, j, 1) + Jl[3 * i + 2] * RC(s->R, j, 2);
    for (int q = 0; q < s->ncols; ++q) {
        const int c = s->cols[q];
        const double *v = a->J + 6 * c, *w = v + 3;
        s->A[c] = v[0] + w[1] * p[2] - w[2] * p[1];
        s->A[nv + c] = v[1] + w[2] * p[0] - w[0] * p[2];
        s->A[2 * nv + c] = v[2] + w[0] * p[1] - w[1] * p[0];
        for (int i = 0; i < 3; ++i) s->A[(3 + i) * nv + c] = M[3 * i] * w[0] + M[3 * i + 1] * w[1] + M[3 * i + 2] * w[2];
    }
    for (int i = 0; i < 3; ++i) { s->b[i] = g * (pt[i] - p[i]); s->b[3 + i] = -g * le[i]; }
}

void occtrl_frame_rows(const frame_args *a) {
    for (int k = 0; k < a->n; ++k) slot_rows(a, a->slot + k);
}

/* The errors e = [p - p*, log3(R*' R)] (kind 2) or (p - p*)[rows] of the slots with e, and
   the largest miss of the step's aim (1 - gain) e0 over them: |position| + 0.1 m |orientation|
   for a pose, |e| otherwise (NaN when an error is NaN). */
double occtrl_frame_errors(const frame_args *a) {
    double worst = 0.0;
    for (int k = 0; k < a->n; ++k) {
        const frame_slot *s = a->slot + k;
        if (!s->e) continue;
        if (s->kind == 2) {
            double E[9], th;
            rotation_error(s->Rt, s->R, E);
            log3(E, s->e + 3, &th);
            for (int i = 0; i < 3; ++i) s->e[i] = s->p[i] - s->pt[i];
        } else {
            for (int r = 0; r < s->nrows; ++r) s->e[r] = s->p[s->rows[r]] - s->pt[s->rows[r]];
        }
        const double c = 1.0 - s->gain;
        double sq[2] = {0.0, 0.0};
        for (int r = 0; r < s->nrows; ++r) { const double m = s->e[r] - c * s->e0[r]; sq[s->kind == 2 && r >= 3] += m * m; }
        const double w = sqrt(sq[0]) + 0.1 * sqrt(sq[1]);
        if (w > worst || w != w) worst = w;
    }
    return worst;
}

/* log3 and Jlog3 of a row-major rotation (the self-test's entry) */
void occtrl_log3_jlog3(const double *R, double *w, double *J) {
    double th;
    log3(R, w, &th);
    jlog3(th, w, J);
}
"""


class FrameSlot(ctypes.Structure):
    """One task's entry of the kernel (the C ``frame_slot``)."""

    _fields_ = [
        ("kind", ctypes.c_int), ("nrows", ctypes.c_int), ("rows", ctypes.c_int * 3), ("ncols", ctypes.c_int),
        ("cols", ctypes.c_void_p), ("p", ctypes.c_void_p), ("R", ctypes.c_void_p), ("pt", ctypes.c_void_p),
        ("Rt", ctypes.c_void_p), ("gain", ctypes.c_double), ("A", ctypes.c_void_p), ("b", ctypes.c_void_p),
        ("e", ctypes.c_void_p), ("e0", ctypes.c_void_p),
    ]  # fmt: skip


class FrameArgs(ctypes.Structure):
    """The kernel's argument block (the C ``frame_args``)."""

    _fields_ = [("nv", ctypes.c_int), ("n", ctypes.c_int), ("J", ctypes.c_void_p), ("slot", ctypes.c_void_p)]


def declare(lib: ctypes.CDLL) -> None:
    lib.occtrl_frame_rows.restype = None
    lib.occtrl_frame_errors.restype = ctypes.c_double
    for fn in (lib.occtrl_frame_rows, lib.occtrl_frame_errors):
        fn.argtypes = [ctypes.c_void_p]  # the address of a FrameArgs
    lib.occtrl_log3_jlog3.restype = None
    lib.occtrl_log3_jlog3.argtypes = [ctypes.c_void_p] * 3


def rotations(rng: np.random.Generator) -> list[np.ndarray]:
    """Rotations about random, coordinate and diagonal axes by angles from 1e-9 rad to pi
    (the series and the near-pi branches of log3), and a matrix 1e-9 off orthonormal."""
    import pinocchio as pin

    out = [np.eye(3)]
    for angle in (1e-9, 3e-6, 1e-5, 0.3, 2.0, np.pi - 1e-3, np.pi - 1e-7, np.pi):
        for axis in (rng.standard_normal(3), *np.eye(3), (1.0, -1.0, 0.0)):
            out.append(pin.exp3(angle * np.asarray(axis) / np.linalg.norm(axis)))
    out.append(pin.exp3(rng.standard_normal(3)) + 1e-9 * rng.standard_normal((3, 3)))
    return out
