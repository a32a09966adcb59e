"""The whole-body layer: one tick's task-space inverse dynamics QP on a
floating-base MuJoCo model (daqp), tasks set by the gait, torques out."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ._model import RobotModel, joint_couplings

__all__ = ["K_COM_Z", "WholeBody"]

# The gains are task-space PD gains on accelerations [1/s^2] (critically
# damped); the weights rank the tasks in the QP. They are the
# robot-independent part of the controller, set by the control rate, not by
# the robot's size: a task error of 1 cm asks 3-4 m/s^2 of the swing foot,
# 1 m/s^2 of the CoM height, whatever the robot.
K_COM_Z = 100.0
_K_SWING = 400.0
_K_UPRIGHT = 200.0
_K_POSTURE = 100.0
_W_STANCE = 1e3     # the stance foot does not accelerate (its contact holds it)
_W_COM = 300.0      # the LIP's CoM acceleration: the plan holds only if it does
_W_SWING = 100.0
_W_PELVIS = 50.0    # the trunk gives way first: its rotation buffers a push
_W_TORSO = 25.0
_W_POSTURE_LEG = 1e-4   # the legs are set by the feet and the CoM
_W_POSTURE = 1e-3       # arms and waist: at the posture unless needed
_REG = 1e-6         # on accelerations and forces, so the QP is strictly convex
_FRICTION = 0.8     # share of the floor's friction the QP may use
_STIFF_TICKS = 5.0  # a damper that stops its joint within this many ticks is cancelled


def _stiff_dampers(m: Any, M: np.ndarray, dofs: np.ndarray, dt: float) -> np.ndarray:
    """The damping [N m s] the motors cancel at each driven dof: all of a
    damper whose time constant ``M_ii / D_i`` [s] is under ``_STIFF_TICKS``
    control ticks, none of a slower one.

    A damper that fast takes any acceleration the QP asks for away within
    the tick: the Apptronik Apollo's (up to 200 N m s, 2.7-11 ms) left it
    unable to follow its plan, and it fell after 9 s on every start. A slower
    one steadies the joint and is left to act: the Robotis OP3's (1.08 N m s,
    42 ms, on 5 N m servos) cancelled felled it on 3 starts of 3.
    """
    D = m.dof_damping[dofs]
    return np.where(D * (_STIFF_TICKS * dt) > np.diag(M)[dofs], D, 0.0)


class WholeBody:
    """One tick's task-space inverse dynamics on a floating-base MuJoCo
    model, a QP in ``x = (qdd, f)``:

    * equalities: the floating base's rows of ``M qdd + h = J_c^T f``
      (``h`` gravity and Coriolis, ``f`` the 3-D forces at the contact
      points of the feet on the floor), and the same rows of the joints no
      actuator drives, with their passive forces;
    * bounds: ``f_z >= 0`` and ``|f_x|, |f_y| <= mu f_z`` per point; the
      joint torques ``tau = M_a qdd + h_a - J_c,a^T f`` within the motors'
      peak torques;
    * cost: sum of ``w ||J qdd + Jdot qd - a_des||^2`` over the tasks.

    :meth:`solve` returns the actuators' controls, which the motors apply
    until the next tick: every actuator becomes a torque source.
    """

    def __init__(self, rm: RobotModel, d: Any, q0: np.ndarray) -> None:
        import daqp
        import mujoco

        m = rm.m
        self.mj, self.daqp, self.m, self.d, self.rm = mujoco, daqp, m, d, rm
        nv, nu = m.nv, m.nu
        self.nv, self.nu = nv, nu
        dof = rm.act_dof
        # joints coupled by an equality (q1 - q1_0 = poly(q2 - q2_0)): the
        # dependent one follows as a task; its constraint force is free, so
        # it is no passive joint's equation
        self.coupled = joint_couplings(m)
        self.gear = np.where(dof >= 0, np.abs(m.actuator_gear[:, 0]), 1.0)
        self.gear[self.gear == 0] = 1.0
        self.driven = np.nonzero(dof >= 0)[0]      # actuators with a joint of their own
        self.adofs = dof[self.driven]              # their dofs
        self.pdofs = np.array(sorted(set(range(6, nv)) - set(self.adofs.tolist())
                                     - {c[0] for c in self.coupled}), dtype=int)
        self.na = len(self.adofs)
        # slices where they are one (every joint driven, in order), as the
        # rows of M are then read without a copy
        self.ad: Any = (slice(6, nv) if self.adofs.tolist() == list(range(6, nv))
                        else self.adofs)
        self.eq: Any = (slice(0, 6) if not len(self.pdofs)
                        else np.concatenate([np.arange(6), self.pdofs]))
        self.tau_max = rm.tau_max[self.driven] * self.gear[self.driven]
        # every actuator becomes a torque source: force = ctrl [N m]
        m.actuator_gainprm[:] = 0.0
        m.actuator_gainprm[:, 0] = 1.0
        m.actuator_biasprm[:] = 0.0
        m.actuator_dyntype[:] = 0
        m.actuator_ctrlrange[:, 0] = -rm.tau_max
        m.actuator_ctrlrange[:, 1] = rm.tau_max
        m.actuator_ctrllimited[:] = 1
        leg = {int(m.jnt_dofadr[j]) for s in rm.legs for j in rm.legs[s]}
        self.w_posture = np.array([_W_POSTURE_LEG if i in leg else _W_POSTURE
                                   for i in range(6, nv)])
        self.q0 = q0[7:].copy()
        self.pelvis, self.torso = rm.pelvis, rm.torso
        self.site, self.body = rm.foot_site, rm.foot_body
        self.points = rm.points
        self.mu = _FRICTION * rm.floor_friction
        self.M = np.zeros((nv, nv))
        self.jp, self.jr = np.zeros((3, nv)), np.zeros((3, nv))
        self.jdp, self.jdr = np.zeros((3, nv)), np.zeros((3, nv))
        self.Jcom = np.zeros((3, nv))
        self.Jcom_prev: np.ndarray | None = None
        self._pyramids: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
        self.cancel: np.ndarray | None = None   # set on the first tick, from its M
        self._cancel_known = False
        self.rows: list[np.ndarray] = []
        self.rhs: list[np.ndarray] = []
        self.wts: list[float] = []

    def begin(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Kinematics and dynamics of the measured state; the CoM and its
        velocity [m, m/s]."""
        mj, m, d = self.mj, self.m, self.d
        mj.mj_forward(m, d)
        mj.mj_subtreeVel(m, d)
        mj.mj_fullM(m, d, self.M)
        if not self._cancel_known:  # none on a robot without stiff dampers, to the bit
            c = _stiff_dampers(m, self.M, self.adofs, dt)
            self.cancel, self._cancel_known = (c if c.any() else None), True
        mj.mj_jacSubtreeCom(m, d, self.Jcom, self.pelvis)
        # d/dt J_com qd by a difference over the tick (MuJoCo has no
        # subtree-CoM Jacobian derivative)
        self.dJcom = (np.zeros(3) if self.Jcom_prev is None else
                      (self.Jcom - self.Jcom_prev) @ d.qvel / dt)
        self.Jcom_prev = self.Jcom.copy()
        self.rows, self.rhs, self.wts = [], [], []
        for dof1, q2, dof2, c in self.coupled:
            J = np.zeros((1, self.nv))
            J[0, dof1] = 1.0
            b = 0.0
            if q2 >= 0:  # qdd1 = p'(x) qdd2 + p''(x) qd2^2, x = q2 - q2_0
                x = d.qpos[q2] - m.qpos0[q2]
                J[0, dof2] -= c[1] + 2 * c[2] * x + 3 * c[3] * x**2 + 4 * c[4] * x**3
                b = (2 * c[2] + 6 * c[3] * x + 12 * c[4] * x**2) * d.qvel[dof2] ** 2
            self._task(J, np.array([b]), _W_STANCE)
        return d.subtree_com[self.pelvis].copy(), d.subtree_linvel[self.pelvis].copy()

    def _task(self, J: np.ndarray, b: np.ndarray, w: float) -> None:
        self.rows.append(J)
        self.rhs.append(b)
        self.wts.append(w)

    def foot_frame(self, side: str) -> tuple[np.ndarray, np.ndarray]:
        """A foot frame's position [m] and rotation (its site's, or its
        body's without a site)."""
        d, s = self.d, self.site[side]
        if s is not None:
            return d.site_xpos[s], d.site_xmat[s].reshape(3, 3)
        b = self.body[side]
        return d.xpos[b], d.xmat[b].reshape(3, 3)

    def _foot6(self, side: str) -> tuple[np.ndarray, np.ndarray]:
        mj, m, d = self.mj, self.m, self.d
        s, b = self.site[side], self.body[side]
        if s is not None:
            mj.mj_jacSite(m, d, self.jp, self.jr, s)
            mj.mj_jacDot(m, d, self.jdp, self.jdr, d.site_xpos[s], b)
        else:
            mj.mj_jacBody(m, d, self.jp, self.jr, b)
            mj.mj_jacDot(m, d, self.jdp, self.jdr, d.xpos[b], b)
        J = np.vstack([self.jp, self.jr])
        return J, np.concatenate([self.jdp @ d.qvel, self.jdr @ d.qvel])

    @staticmethod
    def _rot_err(R_des: np.ndarray, R: np.ndarray) -> np.ndarray:
        # the rotation vector from R to R_des, world frame [rad]
        E = R_des @ R.T
        v = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
        s = np.linalg.norm(v)
        c = 0.5 * (np.trace(E) - 1.0)
        return v if s < 1e-12 else v * (math.atan2(s, c) / s)

    def com(self, a: np.ndarray) -> None:
        """The CoM to accelerate at ``a`` [m/s^2]."""
        self._task(self.Jcom, a - self.dJcom, _W_COM)

    def foot_still(self, side: str) -> None:
        """A foot not to accelerate (its contact holds it)."""
        J, dJ = self._foot6(side)
        self._task(J, -dJ, _W_STANCE)

    def foot_to(self, side: str, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray,
                R_des: np.ndarray) -> None:
        """The foot frame to ``pos`` [m] moving at ``vel``, flat, ``R_des``."""
        J, dJ = self._foot6(side)
        d, k, kr = self.d, _K_SWING, _K_UPRIGHT
        lv = self.rm.level[side]
        if lv is not None:  # a foot frame that is not level itself
            R_des = R_des @ lv
        v = J @ d.qvel
        p, R = self.foot_frame(side)
        a_lin = acc + k * (pos - p) + 2 * math.sqrt(k) * (vel - v[:3])
        a_ang = kr * self._rot_err(R_des, R) - 2 * math.sqrt(kr) * v[3:]
        self._task(J, np.concatenate([a_lin, a_ang]) - dJ, _W_SWING)

    def upright(self, R_des: np.ndarray) -> None:
        """Pelvis and torso to ``R_des``, at rest."""
        mj, m, d, k = self.mj, self.m, self.d, _K_UPRIGHT
        for b, w, lv in ((self.pelvis, _W_PELVIS, self.rm.level["pelvis"]),
                         (self.torso, _W_TORSO, self.rm.level["torso"])):
            mj.mj_jacBody(m, d, None, self.jr, b)
            a = k * self._rot_err(R_des if lv is None else R_des @ lv, d.xmat[b].reshape(3, 3)) \
                - 2 * math.sqrt(k) * (self.jr @ d.qvel)
            self._task(self.jr.copy(), a, w)

    def set_floor_friction(self, mu: float) -> None:
        """The floor's sliding friction under the feet now: the QP uses
        :data:`_FRICTION` of it."""
        if _FRICTION * mu != self.mu:
            self.mu = _FRICTION * mu
            self._pyramids.clear()

    def _friction(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The rows of ``k`` contact points' friction pyramids (``f_z >= 0``,
        ``|f_x|, |f_y| <= mu f_z``) over their forces, their bounds, and the
        QP's constraint senses: the same every tick with as many points, so
        built once per ``k``."""
        if k not in self._pyramids:
            mu = self.mu
            Cf = np.zeros((5 * k, 3 * k))
            lof = np.empty(5 * k)
            hif = np.empty(5 * k)
            for j in range(k):
                r, o = 5 * j, 3 * j
                Cf[r, o + 2] = 1.0
                Cf[r + 1, [o, o + 2]] = (1.0, -mu)
                Cf[r + 2, [o, o + 2]] = (-1.0, -mu)
                Cf[r + 3, [o + 1, o + 2]] = (1.0, -mu)
                Cf[r + 4, [o + 1, o + 2]] = (-1.0, -mu)
                lof[r], hif[r] = 0.0, 1e9
                lof[r + 1:r + 5], hif[r + 1:r + 5] = -1e9, 0.0
            ne = 6 + len(self.pdofs)
            sense = np.zeros(ne + self.na + 5 * k, dtype=np.int32)
            sense[:ne] = 5  # the floating base's and the passive joints' equations
            self._pyramids[k] = (Cf, lof, hif, sense)
        return self._pyramids[k]

    def solve(self, contact: tuple[str, ...]) -> np.ndarray:
        """The actuators' controls [N m] for the tasks set since
        :meth:`begin`, the feet in ``contact`` carrying the robot."""
        mj, m, d, nv = self.mj, self.m, self.d, self.nv
        Jc = []
        for s in contact:
            R = d.xmat[self.body[s]].reshape(3, 3)
            for pt in self.points[s]:
                J = np.zeros((3, nv))
                mj.mj_jac(m, d, J, None, d.xpos[self.body[s]] + R @ pt, self.body[s])
                Jc.append(J)
        Jc_ = np.vstack(Jc)
        nf = Jc_.shape[0]
        nx = nv + nf
        A = np.vstack(self.rows)
        W = np.concatenate([np.full(r.shape[0], w)
                            for r, w in zip(self.rows, self.wts, strict=True)])
        b = np.concatenate(self.rhs)
        AW = A.T * W
        H = np.zeros((nx, nx))
        H[:nv, :nv] = 2.0 * AW @ A
        f = np.zeros(nx)
        f[:nv] = -2.0 * AW @ b
        # posture: the identity rows of the joints, added in place
        qd = d.qvel
        a_post = _K_POSTURE * (self.q0 - d.qpos[7:]) - 2 * math.sqrt(_K_POSTURE) * qd[6:]
        i = np.arange(6, nv)
        H[i, i] += 2.0 * self.w_posture
        f[6:nv] -= 2.0 * self.w_posture * a_post
        H[np.arange(nx), np.arange(nx)] += _REG
        # gravity and Coriolis, and the dampers the motors cancel
        h = d.qfrc_bias
        k = nf // 3
        Cf, lof, hif, sense = self._friction(k)
        eq, ad = self.eq, self.ad
        hd = h[ad] + self.cancel * d.qvel[ad] if self.cancel is not None else h[ad]
        ne, na = 6 + len(self.pdofs), self.na
        C = np.zeros((ne + na + 5 * k, nx))
        lo = np.empty(ne + na + 5 * k)
        hi = np.empty(ne + na + 5 * k)
        C[:ne, :nv] = self.M[eq]
        C[:ne, nv:] = -Jc_[:, eq].T
        lo[:ne] = -h[eq]
        if len(self.pdofs):  # the joints no motor drives: their springs and dampers only
            lo[:ne] += d.qfrc_passive[eq]
        hi[:ne] = lo[:ne]
        C[ne:ne + na, :nv] = self.M[ad]
        C[ne:ne + na, nv:] = -Jc_[:, ad].T
        lo[ne:ne + na] = -self.tau_max - hd
        hi[ne:ne + na] = self.tau_max - hd
        C[ne + na:, nv:] = Cf
        lo[ne + na:] = lof
        hi[ne + na:] = hif
        x, _, flag, _ = self.daqp.solve(H, f, C, hi, lo, sense)
        if flag < 1:  # no feasible torques: the best unconstrained ones, clipped
            x = np.linalg.solve(H, -f)
        tau = self.M[ad] @ x[:nv] + hd - Jc_[:, ad].T @ x[nv:]
        ctrl = np.zeros(self.nu)
        ctrl[self.driven] = np.clip(tau, -self.tau_max, self.tau_max) / self.gear[self.driven]
        return ctrl
