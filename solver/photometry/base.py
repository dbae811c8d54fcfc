"""The contract every luminous intensity distribution fulfils, and the photometric frame.

Photometric frame (the luminaire's local axes, right-handed):

* gamma = 0 points along local -Z (the nadir), gamma = 180 along local +Z;
* C = 0 lies along local +X, C = 90 along local +Y: C grows counter-clockwise
  seen from above (from +Z looking down), as in EULUMDAT and IES type C files.

A local unit direction is therefore

    d = (sin(gamma) cos(C), sin(gamma) sin(C), -cos(gamma)).

Every distribution answers in candela (cd) for unit directions given in this
local frame, knows its total luminous flux in lumen (lm), and can draw emission
directions for the photon methods with the probability density known (per
steradian).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


class PhotometryError(ValueError):
    """A photometric file or parameter that cannot be used.

    The message always names the file (or the parameter), the line when there is
    one, and what is wrong.
    """

    def __init__(self, message: str, path: str | None = None, line: int | None = None):
        self.path = path
        self.line = line
        self.reason = message
        where = ""
        if path is not None:
            where = f"{path}"
            if line is not None:
                where += f", line {line}"
            where += ": "
        super().__init__(where + message)


def directions_to_angles(directions_local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit local directions (N, 3) -> (C, gamma) in degrees, C in [0, 360), gamma in [0, 180]."""
    d = np.asarray(directions_local, dtype=np.float64)
    gamma = np.degrees(np.arccos(np.clip(-d[..., 2], -1.0, 1.0)))
    c = np.degrees(np.arctan2(d[..., 1], d[..., 0])) % 360.0
    return c, gamma


def angles_to_directions(c_deg: np.ndarray, gamma_deg: np.ndarray) -> np.ndarray:
    """(C, gamma) in degrees -> unit local directions (..., 3)."""
    c = np.radians(np.asarray(c_deg, dtype=np.float64))
    g = np.radians(np.asarray(gamma_deg, dtype=np.float64))
    sg = np.sin(g)
    return np.stack([sg * np.cos(c), sg * np.sin(c), -np.cos(g)], axis=-1)


@runtime_checkable
class Distribution(Protocol):
    """A luminous intensity distribution in the photometric frame above."""

    #: total luminous flux emitted, lm (the integral of intensity_cd over the sphere)
    flux_lm: float

    def intensity_cd(self, directions_local: np.ndarray) -> np.ndarray:
        """Luminous intensity (cd) towards unit local directions (N, 3) -> (N,)."""

    def sample_directions(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Draw n unit local directions with density proportional to the intensity.

        Returns (directions (n, 3), pdf_per_sr (n,)). For an exact sampler the pdf
        equals intensity_cd / flux_lm.
        """

    def pdf_per_sr(self, directions_local: np.ndarray) -> np.ndarray:
        """Density (1/sr) with which sample_directions draws these directions."""

    # Optional (the photon tracer's quasi-random emission uses it where present):
    # directions_from_uniforms(u (n, 2)) -> (directions (n, 3), pdf 1/sr), a deterministic map
    # of the unit square, so stratified u give stratified directions; the pdf need not equal
    # intensity / flux (the photon weights I / pdf correct it).

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Plain arrays that `distribution_from_arrays` turns back into an equal distribution."""
