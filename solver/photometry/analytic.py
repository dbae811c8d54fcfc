"""Closed-form intensity distributions: the lights Blender has without a photometric file.

* `Isotropic`: a point light, I(l) = I0 in every direction, flux 4 pi I0.
* `Lambertian`: a flat diffuse emitter facing local -Z (a Blender area light),
  I = I0 cos(gamma) for gamma < 90 deg, else 0; flux pi I0.
* `Cone`: a spot light, isotropic inside the half-angle about local -Z, zero
  outside; flux 2 pi I0 (1 - cos(half_angle)).

All sample their directions exactly (pdf = I / flux).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import PhotometryError

_GOLDEN = (5.0**0.5 - 1.0) / 2.0


def shifted_lattice(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n points of the Fibonacci lattice in the unit square, randomly shifted (Cranley-Patterson).

    Each point is uniformly distributed on its own (so estimates stay unbiased), while the
    set covers the square far more evenly than independent points: emission directions
    drawn from it are stratified, which cuts the variance of everything the primary
    photons carry. The point order is randomly permuted (chunks must not see a pattern).
    """
    k = rng.permutation(n).astype(np.float64)
    shift = rng.random(2)
    return (k / n + shift[0]) % 1.0, (k * _GOLDEN + shift[1]) % 1.0


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not np.isfinite(value) or value < 0.0:
        raise PhotometryError(f"{name} must be a finite number >= 0, got {value!r}")
    return value


@dataclass(frozen=True)
class Isotropic:
    """Uniform intensity I0 (cd) in all directions."""

    intensity: float

    def __post_init__(self):
        object.__setattr__(self, "intensity", _check_positive("intensity (cd)", self.intensity))

    @classmethod
    def from_flux(cls, flux_lm: float) -> "Isotropic":
        return cls(_check_positive("flux (lm)", flux_lm) / (4.0 * np.pi))

    @property
    def flux_lm(self) -> float:
        return 4.0 * np.pi * self.intensity

    def intensity_cd(self, directions_local):
        d = np.asarray(directions_local)
        return np.full(d.shape[0], self.intensity)

    def sample_directions(self, rng, n):
        return self._from_uniforms(rng.random(n), rng.random(n))

    def sample_directions_stratified(self, rng, n):
        return self._from_uniforms(*shifted_lattice(rng, n))

    def directions_from_uniforms(self, u):
        """Directions and pdf (1/sr) from points u (n, 2) of the unit square (inversion)."""
        return self._from_uniforms(u[:, 0], u[:, 1])

    def _from_uniforms(self, u1, u2):
        z = 1.0 - 2.0 * u1
        phi = 2.0 * np.pi * u2
        s = np.sqrt(np.maximum(0.0, 1.0 - z * z))
        d = np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)
        return d, np.full(u1.size, 1.0 / (4.0 * np.pi))

    def pdf_per_sr(self, directions_local):
        return np.full(np.asarray(directions_local).shape[0], 1.0 / (4.0 * np.pi))

    def to_arrays(self):
        return {"kind": np.array("isotropic"), "intensity_cd": np.array(self.intensity)}


@dataclass(frozen=True)
class Lambertian:
    """I = I0 cos(gamma) towards the lower hemisphere (local -Z), zero above."""

    peak_intensity: float

    def __post_init__(self):
        object.__setattr__(
            self, "peak_intensity", _check_positive("peak intensity (cd)", self.peak_intensity)
        )

    @classmethod
    def from_flux(cls, flux_lm: float) -> "Lambertian":
        return cls(_check_positive("flux (lm)", flux_lm) / np.pi)

    @property
    def flux_lm(self) -> float:
        return np.pi * self.peak_intensity

    def intensity_cd(self, directions_local):
        d = np.asarray(directions_local, dtype=np.float64)
        return self.peak_intensity * np.maximum(0.0, -d[:, 2])

    def sample_directions(self, rng, n):
        return self._from_uniforms(rng.random(n), rng.random(n))

    def sample_directions_stratified(self, rng, n):
        return self._from_uniforms(*shifted_lattice(rng, n))

    def directions_from_uniforms(self, u):
        """Directions and pdf (1/sr) from points u (n, 2) of the unit square (inversion)."""
        return self._from_uniforms(u[:, 0], u[:, 1])

    def _from_uniforms(self, u1, u2):
        # cosine-weighted hemisphere about -Z (Malley's method)
        r = np.sqrt(u1)
        phi = 2.0 * np.pi * u2
        cz = np.sqrt(np.maximum(0.0, 1.0 - r * r))
        d = np.stack([r * np.cos(phi), r * np.sin(phi), -cz], axis=1)
        return d, cz / np.pi

    def pdf_per_sr(self, directions_local):
        d = np.asarray(directions_local, dtype=np.float64)
        return np.maximum(0.0, -d[:, 2]) / np.pi

    def to_arrays(self):
        return {"kind": np.array("lambertian"), "peak_intensity_cd": np.array(self.peak_intensity)}


@dataclass(frozen=True)
class Cone:
    """Uniform intensity I0 (cd) inside `half_angle_deg` about local -Z, zero outside."""

    intensity: float
    half_angle_deg: float

    def __post_init__(self):
        object.__setattr__(self, "intensity", _check_positive("intensity (cd)", self.intensity))
        a = float(self.half_angle_deg)
        if not (0.0 < a <= 180.0):
            raise PhotometryError(f"cone half-angle must be in (0, 180] deg, got {a!r}")
        object.__setattr__(self, "half_angle_deg", a)

    @classmethod
    def from_flux(cls, flux_lm: float, half_angle_deg: float) -> "Cone":
        omega = 2.0 * np.pi * (1.0 - np.cos(np.radians(half_angle_deg)))
        return cls(_check_positive("flux (lm)", flux_lm) / omega, half_angle_deg)

    @property
    def _cos_edge(self) -> float:
        return float(np.cos(np.radians(self.half_angle_deg)))

    @property
    def flux_lm(self) -> float:
        return 2.0 * np.pi * (1.0 - self._cos_edge) * self.intensity

    def intensity_cd(self, directions_local):
        d = np.asarray(directions_local, dtype=np.float64)
        return np.where(-d[:, 2] >= self._cos_edge, self.intensity, 0.0)

    def sample_directions(self, rng, n):
        return self._from_uniforms(rng.random(n), rng.random(n))

    def sample_directions_stratified(self, rng, n):
        return self._from_uniforms(*shifted_lattice(rng, n))

    def directions_from_uniforms(self, u):
        """Directions and pdf (1/sr) from points u (n, 2) of the unit square (inversion)."""
        return self._from_uniforms(u[:, 0], u[:, 1])

    def _from_uniforms(self, u1, u2):
        cz = self._cos_edge + (1.0 - self._cos_edge) * u1
        phi = 2.0 * np.pi * u2
        s = np.sqrt(np.maximum(0.0, 1.0 - cz * cz))
        d = np.stack([s * np.cos(phi), s * np.sin(phi), -cz], axis=1)
        return d, np.full(u1.size, 1.0 / (2.0 * np.pi * (1.0 - self._cos_edge)))

    def pdf_per_sr(self, directions_local):
        d = np.asarray(directions_local, dtype=np.float64)
        inside = -d[:, 2] >= self._cos_edge
        return np.where(inside, 1.0 / (2.0 * np.pi * (1.0 - self._cos_edge)), 0.0)

    def to_arrays(self):
        return {
            "kind": np.array("cone"),
            "intensity_cd": np.array(self.intensity),
            "half_angle_deg": np.array(self.half_angle_deg),
        }
