"""Validation cases: scenes (from `solver.scenes`), their exact references (from `reference_solutions`)
and the paper's published numbers (/work/shared/paper/NOTES.md). No solver calls here.

Every reference is computed by the project's own exact code; the shared JSON files are read only to
check that they agree with it (`shared_*_check`).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from reference_solutions import configuration_factors, enclosures, paper_room, sobolev
from reference_solutions.radiosity import BoxRadiosity

SHARED = Path(os.environ.get("LUCERNA_SHARED", "/work/shared"))

# -- Sobolev's problem ---------------------------------------------------------------------------

SOBOLEV = {"rho1": 0.9, "rho2": 0.9, "h1": 0.5, "h2": 0.5, "half_size_m": 200.0}
SOBOLEV_RADII = np.round(np.arange(0.0, 2.0001, 0.1), 10)

#: NOTES.md, validation 1 (the paper scored five control points)
PAPER_SOBOLEV = [
    ("paper: photon maps", "2 s", 3.64, 0.0496, 0.9963),
    ("paper: local estimations", "2 s", 2.14, 0.0214, 0.9999),
    ("DIALux evo", "2 s", 4.97, 0.0717, 0.9931),
    ("Lightscape 3.2, radiosity", "10 s", 5.55, 0.0552, 0.9995),
]


def sobolev_reference(radii=SOBOLEV_RADII) -> tuple[np.ndarray, np.ndarray]:
    """(direct, reflected) illuminance on plane 1, lux, exact."""
    s = SOBOLEV
    direct = sobolev.direct_lux(radii, s["h1"])
    refl = sobolev.reflected_lux(radii, 1, s["rho1"], s["rho2"], s["h1"], s["h2"])
    return direct, refl


def shared_sobolev_check() -> list[tuple[str, float]]:
    """Max |JSON - code| / code per case and plane, for the reflected illuminance."""
    data = json.loads((SHARED / "reference" / "sobolev.json").read_text())
    out = []
    for case in data["cases"]:
        for plane in (1, 2):
            vals = [v for v in case["values"] if v["plane"] == plane]
            r = np.array([v["r_m"] for v in vals])
            js = np.array([v["reflected_lux"] for v in vals])
            code = sobolev.reflected_lux(r, plane, case["rho1"], case["rho2"], case["h1_m"], case["h2_m"])
            out.append((f"rho {case['rho1']:g}/{case['rho2']:g} plane {plane}", float(np.max(np.abs(js / code - 1)))))
    return out


def sobolev_metrics(estimate: np.ndarray, reference: np.ndarray) -> dict:
    """The paper's Table 1 measures: mean relative error, RMS (lx), Pearson r."""
    e, r = np.asarray(estimate, float), np.asarray(reference, float)
    return {
        "mean_rel": float(np.mean(np.abs(e / r - 1.0))),
        "max_rel": float(np.max(np.abs(e / r - 1.0))),
        "rms": float(np.sqrt(np.mean((e - r) ** 2))),
        "pearson": float(np.corrcoef(e, r)[0, 1]),
    }


# -- the paper's room --------------------------------------------------------------------------

ROOM = paper_room.ROOM
ROOM_RHOS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
ROOM_FLOOR_FRACTION = paper_room.ROOM_FLOOR_FRACTION

#: NOTES.md, validation 2: rho -> (photon maps, local est., DIALux, Lightscape, three-surface balance)
PAPER_ROOM = {
    0.9: (5777, 5610, 4272, 3870, 5621),
    0.8: (3222, 3141, 2803, 2707, 3140),
    0.7: (2372, 2331, 2203, 2169, 2326),
    0.6: (1964, 1945, 1881, 1867, 1931),
    0.5: (1728, 1715, 1688, 1680, 1704),
    0.4: (1580, 1571, 1555, 1555, 1561),
    0.3: (1483, 1474, 1470, 1470, 1469),
    0.2: (1419, 1413, 1411, 1413, 1408),
    0.1: (1379, 1378, 1374, 1375, 1370),
    0.0: (1356, 1356, 1353, 1353, 1348),
}
PAPER_ROOM_COLUMNS = ("paper PM", "paper LE", "DIALux", "Lightscape", "paper balance")


def room_subgrid(step: int = 4, first: int = 1, cells: int = 40) -> np.ndarray:
    """Indices (x-major, 40 ix + iy) of a (cells/step)^2 subset of the 40 x 40 floor grid."""
    idx = np.arange(first, cells, step)
    return (idx[:, None] * cells + idx[None, :]).ravel()


# the converged room: reference_solutions.paper_room (shared with the tests and the other benchmarks)
RoomReference, room_reference = paper_room.RoomReference, paper_room.room_reference


# -- closed enclosures -------------------------------------------------------------------------

ENCLOSURE_RHOS = (0.5, 0.7, 0.9, 0.95)


@dataclass
class CubeReference:
    #: (P, 3) patch centres of every face, (P, 3) inward normals
    points: np.ndarray
    normals: np.ndarray
    #: (P,) illuminance at the points: converged exitance gathered at the centres + exact direct there, lux
    values: np.ndarray
    #: (P,) the direct part at the points, lux
    direct: np.ndarray
    #: area mean of the converged (flux-conserving) patch solution, and Phi / (A (1 - rho))
    area_mean: float
    identity: float


def cube_reference(size_m, rho, source_m, flux_lm, patch_m=0.25, refine=5) -> CubeReference:
    """Reference values at the centres of the patch_m patches of a closed box with an isotropic source.

    The radiosity is solved on patches `refine` (odd) times smaller, with exact form factors and the exact patch
    direct flux I Omega; its exitance is gathered at the fine patch centres with exact point-to-patch factors (as
    for the room) and the centres that coincide with the coarse centres are kept. Measured for the 2 m cube
    (rho 0.5): the mean of the 384 values changes by -0.093 % from refine 1 to 3 and -0.016 % from 3 to 5.
    The fine solution's area mean equals Phi / (A (1 - rho)) (flux conservation)."""
    fine = patch_m / refine
    exact = BoxRadiosity(size_m, fine, method="exact")
    centre = BoxRadiosity(size_m, fine, method="centre")
    intensity = flux_lm / (4.0 * np.pi)
    sol = exact.solve(exact.direct_isotropic(source_m, intensity), rho)
    e = exact.join({f: sol[f] for f in exact.faces})
    gathered = centre.split(centre.gather(np.full(e.size, float(rho)) * e))
    k = refine // 2
    pts = np.concatenate([centre.patch_points(f)[k::refine, k::refine].reshape(-1, 3) for f in centre.faces])
    nrm = np.concatenate([
        np.tile(centre.normal(f), (gathered[f][k::refine, k::refine].size, 1)) for f in centre.faces
    ])  # fmt: skip
    refl = np.concatenate([gathered[f][k::refine, k::refine].ravel() for f in centre.faces])
    direct = point_direct_reference(pts, nrm, source_m, intensity)
    ident = enclosures.box_mean_illuminance(flux_lm, *size_m, rho)
    return CubeReference(pts, nrm, direct + refl, direct, float(sol["area_mean"]), float(ident))


def enclosure_mean(flux_lm: float, areas: np.ndarray, rho: float) -> float:
    """Phi / (A (1 - rho)) with A the tessellated surface's own area (exact for any closed polyhedron)."""
    return float(enclosures.enclosure_mean_illuminance(flux_lm, float(np.sum(areas)), rho))


# -- direct light ------------------------------------------------------------------------------


def point_direct_reference(points, normals, source, intensity_cd=1.0) -> np.ndarray:
    v = np.asarray(source, float) - points
    r = np.linalg.norm(v, axis=1)
    return intensity_cd * np.clip(np.einsum("ij,ij->i", v, normals) / r, 0.0, None) / r**2


def table_direct_reference(points, normals) -> np.ndarray:
    """The paper-room luminaire table (shared JSON, linear in gamma) at the room's 100 positions."""
    return paper_room.room_luminaires().illuminance(points, normals)


def rectangle_direct_reference(points, normals, centre, u, v, a, b, flux_lm) -> np.ndarray:
    """Lambertian rectangle emitting along -(u x v) (a luminaire's local -Z)."""
    return configuration_factors.lambertian_rectangle_lux(
        points, normals, centre, u, v, a, b, flux_lm, emitting_side=-1
    )
