"""The symbolic reference of one robot: Pinocchio's terms on SX composed into tipqp's functions."""

from __future__ import annotations

import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from ..folder_swap import remove_stale
from ..model.planner_config import PlannerConfig
from ..paths import work_dir
from .exporter import export_rigid_body
from .functions import build_functions


@dataclass
class SymbolicModel:
    cfg: PlannerConfig
    rigid_body: dict  # Pinocchio-on-SX functions: rnea, crba, com, frames, jacobians, bodies
    info: dict  # exporter's model_info.json
    functions: dict  # tipqp_<robot>_qp / monitor / fk

    def fk(self, q):
        """End-effector poses in C: (nee, 3) positions, (nee, 3, 3) rotations."""
        p, R = self.functions["fk"](q)
        nee = len(self.cfg.end_effectors)
        return np.array(p).reshape(nee, 3), np.array(R).reshape(nee, 3, 3).transpose(0, 2, 1)


def load_symbolic_model(cfg: PlannerConfig, export_dir=None) -> SymbolicModel:
    """export_dir receives the exporter's serialized functions; by default a scratch folder of
    this process under .build/ (removed once they are loaded), so concurrent runs share nothing."""
    if export_dir is not None:
        rb = export_rigid_body(cfg.urdf, cfg.frames, export_dir, locked=cfg.locked)
    else:
        work_dir().mkdir(parents=True, exist_ok=True)
        # a killed run cannot remove its scratch; the next one does
        remove_stale(work_dir(), re.compile(rf"^export-{re.escape(cfg.robot)}-(?P<pid>\d+)-"))
        with tempfile.TemporaryDirectory(prefix=f"export-{cfg.robot}-{os.getpid()}-", dir=work_dir()) as scratch:
            rb = export_rigid_body(cfg.urdf, cfg.frames, Path(scratch), locked=cfg.locked)
    info = rb.pop("model_info")
    return SymbolicModel(cfg, rb, info, build_functions(rb, info, cfg))


__all__ = ["SymbolicModel", "load_symbolic_model", "ca"]
