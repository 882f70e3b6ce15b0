"""Stick-figure poses of the robot from forward kinematics, for panel (f) of the paper's figures.

The joint origins come from Pinocchio's numeric model of the config (model/reduced_model.py: the
model the exporter instantiates on SX, here in double precision), the end-effector points from
the generated `fk` (through the compiled library or the symbolic model), so a compiled run draws
its figure without the exporter. A pose is drawn as polylines in the world frame (C at t = 0, as
the task is): trunk axis, each chain of joint origins from the trunk to a leaf link (out to its
end-effector), spokes to the wheel centres, and the CSP on the support plane. The chains come
from the kinematic tree (Pinocchio's parents), not from link names, so any robot is drawn.
"""

from __future__ import annotations

import numpy as np

from .frames import to_world


def to_pinocchio_q(sym):
    """q (planner order, e.g. wheels first) -> the joint-angle vector the exporter's functions take
    (URDF tree order); joints Pinocchio does not have (a planar base's virtual rates) are dropped."""
    by_name = {j["name"]: int(j["idx_v"]) - 6 for j in sym.info["joints"]}
    n = int(sym.info["nv"]) - 6
    pairs = [(j, by_name[name]) for j, name in enumerate(sym.cfg.joints) if name in by_name]

    def f(q):
        out = np.zeros(n)
        for j, k in pairs:
            out[k] = q[j]
        return out

    return f


class Skeleton:
    """The robot's tree as polylines: one chain of joint origins from the trunk to each leaf
    link (an arm, a torso and its arms, ...), spokes to the wheel centres, the CSP.

    fk(q) -> (ee_p (nee, 3), ee_R): the generated forward kinematics (LibraryFk or SymbolicModel.fk).
    """

    def __init__(self, cfg, fk):
        import pinocchio as pin

        from ..model.reduced_model import build_reduced_model

        model = build_reduced_model(cfg)
        self.model, self.data, self.fk = model, model.createData(), fk
        # body k is the link of joint k + 1 (joint 0 is the universe, joint 1 the free flyer),
        # named, as the exporter does, by the first BODY frame on its joint
        self.names = [
            next((f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == j), model.names[j])
            for j in range(1, model.njoints)
        ]
        parents = [int(model.parents[j]) - 1 for j in range(1, model.njoints)]
        frame_body: dict[str, int] = {}
        for f in model.frames:
            # a BODY frame wins over a joint frame of the same name, as in the exporter
            if f.name not in frame_body or f.type == pin.FrameType.BODY:
                frame_body[f.name] = int(f.parentJoint) - 1
        # planner joint j -> its Pinocchio joint (a planar base's virtual rates have none)
        self.slots = [
            (j, model.joints[model.getJointId(n)]) for j, n in enumerate(cfg.joints) if model.existJointName(n)
        ]
        names = self.names
        self.root = names.index(cfg.root_link) if cfg.root_link in names else 0
        wheel_bodies = {int(model.getJointId(w)) - 1 for w in cfg.wheel_joints if model.existJointName(w)}
        self.wheels = sorted(wheel_bodies)
        children = {i for i in parents if i >= 0}
        self.arms, self.arm_ee = [], []
        for leaf in range(len(names)):
            if leaf in children or leaf == self.root:
                continue
            chain = [leaf]
            while parents[chain[-1]] not in (-1, self.root):
                chain.append(parents[chain[-1]])
            chain.reverse()
            if any(b in wheel_bodies for b in chain):  # a wheel (or its rollers): drawn as a spoke
                continue
            self.arms.append(chain)
            # the end-effector point closes the chain when its frame hangs on the leaf link
            self.arm_ee.append(
                next((k for k, e in enumerate(cfg.end_effectors) if frame_body.get(e.frame) == leaf), None)
            )

    def origins(self, q) -> np.ndarray:
        """(nbodies, 3) joint origins in C of the pose `q` (planner order), the trunk at the identity."""
        import pinocchio as pin

        qp = pin.neutral(self.model)  # free flyer at the identity: C is the world here
        for j, jm in self.slots:
            if jm.nq == 2:  # continuous joint: Pinocchio stores (cos, sin)
                qp[jm.idx_q : jm.idx_q + 2] = [np.cos(q[j]), np.sin(q[j])]
            else:
                qp[jm.idx_q] = q[j]
        pin.forwardKinematics(self.model, self.data, qp)
        return np.array([self.data.oMi[k].translation for k in range(1, self.model.njoints)])

    def lines(self, q, base, csp) -> list[tuple[str, np.ndarray]]:
        """(kind, points (k, 3)) polylines of the pose `q` with C at `base` = (x, y, yaw)."""
        P = self.origins(q)
        ee_p, _ = self.fk(q)
        c = P[self.root]
        tops = [P[a[0]] for a in self.arms if a]
        top_z = max([t[2] for t in tops], default=c[2])
        axis_top = np.array([c[0], c[1], top_z])
        out = [("trunk", np.array([c, axis_top]))]
        for arm, e in zip(self.arms, self.arm_ee):
            pts = [axis_top] + [P[i] for i in arm]
            if e is not None:
                pts.append(ee_p[e])
            out.append(("arm", _dedupe(np.array(pts))))
        for w in self.wheels:
            out.append(("wheel", np.array([c, P[w]])))
        out.append(("csp", np.vstack([csp, csp[:1]])))
        return [(k, to_world(p, base)) for k, p in out]


def _dedupe(pts: np.ndarray) -> np.ndarray:
    """Drop consecutive coincident joint origins (intersecting axes share one point)."""
    keep = [0] + [i for i in range(1, len(pts)) if np.linalg.norm(pts[i] - pts[i - 1]) > 1e-9]
    return pts[keep]


def draw_snapshots(
    ax, skeleton: Skeleton, log: np.ndarray, cols: list[str], csp: np.ndarray, suffixes, n_shots: int = 5
):
    """Panel (f): n_shots poses evenly spaced over the log, coloured from early (light) to late (dark)."""
    import matplotlib

    c = {n: i for i, n in enumerate(cols)}
    qi = [c[f"q_{s}"] for s in suffixes]
    ks = np.unique(np.linspace(0, len(log) - 1, n_shots).round().astype(int))
    cmap = matplotlib.colormaps["viridis"]
    every = []
    for j, k in enumerate(ks):
        col = cmap(0.15 + 0.7 * j / max(len(ks) - 1, 1))
        base = log[k, [c["base_x"], c["base_y"], c["base_yaw"]]]
        for kind, p in skeleton.lines(log[k, qi], base, csp):
            style = {
                "trunk": dict(lw=3),
                "arm": dict(lw=1.8, marker="o", ms=2.5),
                "wheel": dict(lw=1, ls=":"),
                "csp": dict(lw=1, ls="--"),
            }[kind]
            ax.plot(p[:, 0], p[:, 1], p[:, 2], color=col, **style)
            every.append(p)
        ax.plot([], [], color=col, lw=2, label=f"t = {log[k, c['t']]:.2f} s")
    pts = np.vstack(every)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    ax.set_box_aspect(np.maximum(hi - lo, 0.05))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("(f) snapshots of the motion (forward kinematics, world frame)", loc="left", fontsize=10)
