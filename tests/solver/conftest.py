"""Fixtures shared by the solver tests: the paper's room reference, per calculation point."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from reference_solutions.radiosity import BoxRadiosity, PointLuminaires
from solver import scenes

SHARED = Path(os.environ.get("LUCERNA_SHARED", "/work/shared"))


@pytest.fixture(scope="module")
def room_reference():
    """ref(rho) -> (per floor-grid point: exact direct light + the reflected part of the converged
    0.25 m flux-conserving radiosity, lx; the radiosity's floor mean, lx)."""
    data = json.loads((SHARED / "reference" / "paper_room.json").read_text())
    lum = data["luminaire"]
    lums = PointLuminaires(lum["positions"], lum["gamma_deg"], lum["cd"])
    box = BoxRadiosity(data["room"], 0.25, method="exact")
    ed = box.direct(lums, ("gauss", 4))
    pts = scenes.paper_room(0.0).points
    point_direct = lums.illuminance(pts.positions_m, np.array([0.0, 0.0, 1.0]))

    def ref(rho):
        sol = box.solve(ed, rho)
        return point_direct + (sol["floor"] - sol["direct"]["floor"]).ravel(), sol["face_means"]["floor"]

    return ref
