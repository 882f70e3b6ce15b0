"""The symbolic reference of one robot: Pinocchio's terms on SX composed into tipqp's functions."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model.planner_config import PlannerConfig
from ..paths import build_dir
from .exporter import export_rigid_body
from .functions import build_functions


@dataclass
class SymbolicModel:
    cfg: PlannerConfig
    rigid_body: dict          # Pinocchio-on-SX functions: rnea, crba, com, frames, jacobians, bodies
    info: dict                # exporter's model_info.json
    functions: dict           # tipqp_<robot>_qp / monitor / fk

    def fk(self, q):
        """End-effector poses in C: (nee, 3) positions, (nee, 3, 3) rotations."""
        p, R = self.functions["fk"](q)
        nee = len(self.cfg.end_effectors)
        return np.array(p).reshape(nee, 3), np.array(R).reshape(nee, 3, 3).transpose(0, 2, 1)


def load_symbolic_model(cfg: PlannerConfig, export_dir=None) -> SymbolicModel:
    """export_dir receives the exporter's serialized functions (default .build/export/<robot>)."""
    rb = export_rigid_body(cfg.urdf, cfg.frames, export_dir or build_dir() / "export" / cfg.robot, locked=cfg.locked)
    info = rb.pop("model_info")
    return SymbolicModel(cfg, rb, info, build_functions(rb, info, cfg))


__all__ = ["SymbolicModel", "load_symbolic_model", "ca"]
