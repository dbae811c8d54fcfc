"""The paper's room (10 x 10 x 4 m, 100 downlights) converged: the reference every estimator of
the room is scored against, per calculation point of the 40 x 40 floor grid and as a floor mean.

Per point: the converged flux-conserving exitance (0.25 m patches, exact patch-to-patch form
factors, 4 x 4 Gauss direct light) gathered at the cell centres with exact point-to-patch
factors, plus the exact direct light there. Halving the patches changes the floor mean by
0.003 %; a 1/12 m solution moves single points next to the walls by up to 0.24 % (README.md).
The shared JSON (a patch-centre solution) is carried along only to be compared with it.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from .radiosity import BoxRadiosity, PointLuminaires, three_surface_balance

SHARED = Path(os.environ.get("LUCERNA_SHARED", "/work/shared"))
ROOM = (10.0, 10.0, 4.0)
ROOM_FLOOR_FRACTION = 0.749  # NOTES.md: reproduces the paper's balance column to 1 lx


@dataclass
class RoomReference:
    rho: float
    #: converged (flux-conserving, "exact" form factors, 4 x 4 Gauss direct, 0.25 m) floor patch mean
    floor_mean: float
    #: (1600,) illuminance at the 40 x 40 cell centres from the converged exitance, x-major, lux
    centre_grid: np.ndarray
    #: shared JSON (patch-centre solution): floor_grid_mean and its 1600 values
    json_mean: float
    json_grid: np.ndarray
    #: the utilisation-factor three-surface balance (74.9 % direct to the floor)
    balance: float


@lru_cache(maxsize=1)
def room_json() -> dict:
    return json.loads((SHARED / "reference" / "paper_room.json").read_text())


def room_luminaires() -> PointLuminaires:
    lum = room_json()["luminaire"]
    return PointLuminaires(lum["positions"], lum["gamma_deg"], lum["cd"])


@lru_cache(maxsize=1)
def room_boxes():
    """(exact-factor box, centre-factor box, direct exitance on each) of the 0.25 m patches."""
    exact = BoxRadiosity(ROOM, 0.25, method="exact")
    centre = BoxRadiosity(ROOM, 0.25, method="centre")
    lum = room_luminaires()
    return exact, centre, exact.direct(lum, ("gauss", 4)), centre.direct(lum, "centre")


@lru_cache(maxsize=16)
def room_reference(rho: float) -> RoomReference:
    exact, centre, d_exact, d_centre = room_boxes()
    sol = exact.solve(d_exact, rho)
    e = exact.join({f: sol[f] for f in exact.faces})
    # centre values: the converged exitance gathered at the patch centres with exact point-to-patch factors
    r = np.full(e.size, float(rho))
    e_centre = centre.join(d_centre) + centre.gather(r * e)
    grid = centre.split(e_centre)["floor"].ravel()  # [ix, iy] -> x-major
    case = next(c for c in room_json()["cases"] if abs(c["rho"] - rho) < 1e-9)
    total_flux = 100 * 1800.0
    bal = three_surface_balance(*ROOM, rho, total_flux, ROOM_FLOOR_FRACTION)["floor"]
    return RoomReference(
        rho, float(sol["face_means"]["floor"]), grid, float(case["floor_grid_mean"]),
        np.asarray(case["floor_grid_lux"], float), float(bal),
    )  # fmt: skip
