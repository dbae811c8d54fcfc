"""The exported scene: what crosses from Blender (or a test, or a `.npz` package) into the solver.

All lengths in metres, world space, right-handed, Z up (Blender's convention).
World coordinates may be site coordinates (UTM: x ~ 5e5, y ~ 5e6 m): triangles are kept as
given (float64, or float32 when given so), and the ray caster works in a scene-local frame
(`raytrace.RayCaster.origin_m`), so results do not depend on where the model sits.

* `Surfaces`: the scene's triangles (world, float64 or float32 as given), each with its
  material (`materials.py`: diffuse and specular reflectance, clear and diffuse
  transmittance, per colour channel; two-sided) and the index of the object it came
  from. A scalar reflectance rho in [0, 1) per triangle (older scenes) is a grey
  Lambertian material.
* `CalculationPoints`: where illuminance is wanted, each with the unit normal of
  the plane of measurement. They are virtual: they neither block nor reflect.
* `Luminaire`: a light with its photometric frame (see `photometry.base`), its
  intensity distribution, its luminous opening and a scale factor (maintenance
  factor x dimming) that multiplies every intensity.
* `Scene`: the three together.

Construction validates and normalises (dtype, contiguity, ranges), so every
solver module can trust what it receives; errors name the object concerned.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .bounds import column_bounds
from .materials import Material, MaterialError, TriangleMaterials, luminance
from .photometry.base import Distribution
from .photometry.mirror import mirrored, proper_rotation

#: the shapes of a luminous opening (`Luminaire.opening_shape`)
OPENING_SHAPES = ("rectangle", "disk", "ellipse")


class SceneError(ValueError):
    """An exported scene that cannot be computed; the message names the object."""


def _as_array(value, dtype, shape_tail: tuple, what: str) -> np.ndarray:
    a = np.ascontiguousarray(value, dtype=dtype)
    if a.ndim != 1 + len(shape_tail) or a.shape[1:] != shape_tail:
        raise SceneError(f"{what}: expected shape (N, {', '.join(map(str, shape_tail))}), got {a.shape}")
    if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
        raise SceneError(f"{what}: contains NaN or infinite values")
    return a


@dataclass(frozen=True)
class Surfaces:
    """World-space triangles with per-triangle material and object index.

    Either `reflectance` (T,) scalars (a grey Lambertian reflector each, as older scenes
    and packages have it) or `materials` (a table of `Material`) with `material_id` (T,)
    indexing it; then `reflectance` may be None and becomes the luminance (Rec. 709) of
    each triangle's diffuse reflectance. `optics` holds the per-triangle arrays.
    """

    #: (T, 3, 3) world vertices, metres: float64, or float32 when given float32 (never rounded:
    #: float32 resolves only 0.5 m at y = 5.2e6 m, so site coordinates need float64)
    triangles_m: np.ndarray
    #: (T,) float64 diffuse reflectance, 0 <= rho < 1, both faces (with materials: the
    #: luminance of the diffuse reflectance, derived)
    reflectance: np.ndarray | None
    #: (T,) int32 index into `object_names`
    object_id: np.ndarray
    #: the name of each object (for messages and results)
    object_names: tuple[str, ...] = ()
    #: the material table (empty: grey Lambertian materials from `reflectance`)
    materials: tuple[Material, ...] = ()
    #: (T,) int32 index into `materials`
    material_id: np.ndarray | None = None

    def __post_init__(self):
        given = np.asarray(self.triangles_m)
        tri = _as_array(given, np.float32 if given.dtype == np.float32 else np.float64, (3, 3), "triangles_m")
        n = tri.shape[0]
        oid = np.ascontiguousarray(np.broadcast_to(np.asarray(self.object_id, np.int32), (n,)))
        names = tuple(self.object_names) or tuple(f"object {i}" for i in range(int(oid.max(initial=-1)) + 1))
        if n and (oid.min() < 0 or oid.max() >= len(names)):
            raise SceneError("object_id refers to objects that object_names does not list")
        materials = tuple(self.materials)
        if materials:
            for m in materials:
                if not isinstance(m, Material):
                    raise SceneError(f"materials: {m!r} is not a Material")
            if self.material_id is None:
                raise SceneError("materials given without material_id (the material of each triangle)")
            mid = np.ascontiguousarray(np.broadcast_to(np.asarray(self.material_id, np.int32), (n,)))
            if n and (mid.min() < 0 or mid.max() >= len(materials)):
                raise SceneError("material_id refers to materials that the material table does not list")
            optics = TriangleMaterials.from_table(materials, mid)
            rho = np.ascontiguousarray(luminance(optics.diffuse))
            if self.reflectance is not None:
                given = np.broadcast_to(np.asarray(self.reflectance, np.float64), (n,))
                if not np.allclose(given, rho, rtol=0.0, atol=1e-9):
                    i = int(np.argmax(np.abs(given - rho)))
                    raise SceneError(
                        f"object {names[oid[i]]!r}: reflectance {given[i]!r} disagrees with its material "
                        f"{materials[mid[i]].name!r} (diffuse luminance {rho[i]:.6g}); give one or the other"
                    )
        else:
            if self.reflectance is None:
                raise SceneError("surfaces need a reflectance per triangle or a material table")
            rho = np.ascontiguousarray(np.broadcast_to(np.asarray(self.reflectance, np.float64), (n,)))
            bad = ~np.isfinite(rho) | (rho < 0.0) | (rho >= 1.0)
            if np.any(bad):
                i = int(np.argmax(bad))
                raise SceneError(
                    f"object {names[oid[i]]!r}: reflectance {rho[i]!r} is outside [0, 1): "
                    "a surface cannot reflect all the light it receives"
                )
            mid = None
            grey = np.repeat(rho[:, None], 3, axis=1)
            z3 = np.zeros((n, 3))
            optics = TriangleMaterials(grey, z3, np.zeros(n), z3, z3)
        object.__setattr__(self, "triangles_m", tri)
        object.__setattr__(self, "reflectance", rho)
        object.__setattr__(self, "object_id", oid)
        object.__setattr__(self, "object_names", names)
        object.__setattr__(self, "materials", materials)
        object.__setattr__(self, "material_id", mid)
        object.__setattr__(self, "optics", optics)

    @staticmethod
    def with_materials(triangles_m, materials, material_id, object_id, object_names=()) -> "Surfaces":
        """Surfaces from a material table (material errors become SceneError naming the material)."""
        try:
            mats = tuple(m if isinstance(m, Material) else Material(**m) for m in materials)
        except MaterialError as exc:
            raise SceneError(str(exc)) from exc
        return Surfaces(triangles_m, None, object_id, tuple(object_names), mats, material_id)

    @property
    def count(self) -> int:
        return int(self.triangles_m.shape[0])

    def normals(self) -> np.ndarray:
        """(T, 3) float64 unit geometric normals (right-hand rule on the vertex order)."""
        t = self.triangles_m.astype(np.float64)
        n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
        length = np.linalg.norm(n, axis=1, keepdims=True)
        return n / np.where(length > 0.0, length, 1.0)

    def areas_m2(self) -> np.ndarray:
        t = self.triangles_m.astype(np.float64)
        return 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)

    def bounds_m(self) -> tuple[np.ndarray, np.ndarray]:
        if self.count == 0:
            return np.zeros(3), np.zeros(3)
        flat = self.triangles_m.reshape(-1, 3)
        return column_bounds(flat)


@dataclass(frozen=True)
class CalculationPoints:
    """Virtual measurement points: positions and the unit normal of the measured plane."""

    #: (P, 3) float64, metres
    positions_m: np.ndarray
    #: (P, 3) float64 unit normals (the direction light is measured from)
    normals: np.ndarray
    #: (P,) int32 index into `surface_names`
    surface_id: np.ndarray = None
    #: the name of each calculation surface
    surface_names: tuple[str, ...] = ()
    #: (P,) int8 what each point measures (`solver/receivers.py`): 0 planar (default; None = all
    #: planar), 1 cylindrical, 2 semi-cylindrical facing the horizontal part of its normal
    quantity: np.ndarray = None

    def __post_init__(self):
        p = _as_array(self.positions_m, np.float64, (3,), "calculation point positions_m")
        n = _as_array(self.normals, np.float64, (3,), "calculation point normals")
        if n.shape != p.shape:
            raise SceneError(f"calculation points: {p.shape[0]} positions but {n.shape[0]} normals")
        length = np.linalg.norm(n, axis=1)
        if np.any(length < 1e-12):
            i = int(np.argmax(length < 1e-12))
            raise SceneError(f"calculation point {i}: zero-length normal")
        n = np.ascontiguousarray(n / length[:, None])
        sid = self.surface_id
        if sid is None:
            sid = np.zeros(p.shape[0], np.int32)
        sid = np.ascontiguousarray(np.broadcast_to(np.asarray(sid, np.int32), (p.shape[0],)))
        names = tuple(self.surface_names) or tuple(
            f"surface {i}" for i in range(int(sid.max(initial=-1)) + 1)
        )
        object.__setattr__(self, "positions_m", p)
        object.__setattr__(self, "normals", n)
        object.__setattr__(self, "surface_id", sid)
        object.__setattr__(self, "surface_names", names)
        q = self.quantity
        q = np.zeros(p.shape[0], np.int8) if q is None else np.asarray(q, np.int8).reshape(-1)
        q = np.ascontiguousarray(np.broadcast_to(q, (p.shape[0],)))
        if np.any((q < 0) | (q > 2)):
            i = int(np.argmax((q < 0) | (q > 2)))
            raise SceneError(f"calculation point {i}: unknown quantity code {int(q[i])} (0, 1 or 2)")
        object.__setattr__(self, "quantity", q)

    @property
    def count(self) -> int:
        return int(self.positions_m.shape[0])

    def subset(self, index) -> "CalculationPoints":
        return CalculationPoints(
            self.positions_m[index], self.normals[index], self.surface_id[index], self.surface_names,
            self.quantity[index],
        )


@dataclass(frozen=True)
class Luminaire:
    """A luminaire placed in the world.

    `rotation` maps local (photometric) axes to world axes: its columns are the
    world directions of local +X (C = 0), +Y (C = 90) and +Z (gamma = 180; the
    nadir gamma = 0 is -Z); a mirroring one (det < 0, a negative scale) is stored as the
    proper rotation R M with the distribution reflected, C -> -C (`photometry.mirror`).
    `opening_m` is the luminous opening's extent along
    local X, Y and Z (length, width, height); zeros mean a point source.
    `opening_shape`: "rectangle" (a box of those extents, the default), or a flat
    "disk" / "ellipse" in the local XY plane whose diameters are the X and Y
    extents (Blender's DISK and ELLIPSE area lights).
    """

    name: str
    position_m: np.ndarray
    distribution: Distribution
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    opening_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    #: maintenance factor x dimming; multiplies all intensities
    scale: float = 1.0
    #: where photons start and direct-light shadow rays end, relative to the photometric position
    #: (world, m): set by `luminaire_check.check_luminaires` for a luminaire on a surface, which
    #: emits into the room side (a few ray offsets in front of it); zero otherwise
    emission_shift_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    #: "rectangle", "disk" or "ellipse" (see the class docstring)
    opening_shape: str = "rectangle"

    def __post_init__(self):
        pos = np.asarray(self.position_m, np.float64).reshape(3)
        if not np.all(np.isfinite(pos)):
            raise SceneError(f"luminaire {self.name!r}: position is not finite")
        rot = np.asarray(self.rotation, np.float64).reshape(3, 3)
        if not np.all(np.isfinite(rot)):
            raise SceneError(f"luminaire {self.name!r}: orientation is not finite")
        if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-6):
            u, _, vt = np.linalg.svd(rot)  # orthonormalise a slightly off matrix (a scaled Blender object)
            rot = u @ vt
        # a mirror (negative scale): a proper rotation and the distribution reflected, C -> -C
        rot, is_mirror = proper_rotation(rot)
        opening = np.abs(np.asarray(self.opening_m, np.float64).reshape(3))
        scale = float(self.scale)
        if not np.isfinite(scale) or scale < 0.0:
            raise SceneError(f"luminaire {self.name!r}: scale factor {scale!r} must be >= 0")
        if not isinstance(self.distribution, Distribution):
            raise SceneError(f"luminaire {self.name!r}: distribution has no intensity_cd()")
        if is_mirror:
            object.__setattr__(self, "distribution", mirrored(self.distribution))
        object.__setattr__(self, "position_m", pos)
        object.__setattr__(self, "rotation", rot)
        object.__setattr__(self, "opening_m", opening)
        object.__setattr__(self, "scale", scale)
        shift = np.asarray(self.emission_shift_m, np.float64).reshape(3)
        if not np.all(np.isfinite(shift)):
            raise SceneError(f"luminaire {self.name!r}: emission shift is not finite")
        object.__setattr__(self, "emission_shift_m", shift)
        shape = str(self.opening_shape).lower()
        if shape not in OPENING_SHAPES:
            raise SceneError(f"luminaire {self.name!r}: opening shape {self.opening_shape!r} is not one of "
                             f"{', '.join(OPENING_SHAPES)}")
        if shape != "rectangle":
            if opening[2] != 0.0:
                raise SceneError(f"luminaire {self.name!r}: a {shape} opening is flat, but its height is {opening[2]} m")
            if shape == "disk" and not np.isclose(opening[0], opening[1], rtol=1e-6, atol=0.0):
                raise SceneError(f"luminaire {self.name!r}: a disk has one diameter, got {opening[0]} x {opening[1]} m "
                                 "(use 'ellipse')")
            if not np.all(opening[:2] > 0.0):
                shape = "rectangle"  # a point (or a line): nothing round about it
        object.__setattr__(self, "opening_shape", shape)

    @property
    def is_round(self) -> bool:
        return self.opening_shape != "rectangle"

    def opening_offsets(self, u: np.ndarray) -> np.ndarray:
        """Local offsets (N, 3) of points spread uniformly over the opening, from uniforms u (N, 3)
        (the ellipse by r = sqrt(u0), phi = 2 pi u1: uniform in area)."""
        u = np.asarray(u, np.float64)
        if not self.is_round:
            return (u - 0.5) * self.opening_m
        r = np.sqrt(u[:, 0])
        phi = 2.0 * np.pi * u[:, 1]
        half = 0.5 * self.opening_m
        return np.stack([half[0] * r * np.cos(phi), half[1] * r * np.sin(phi), np.zeros(u.shape[0])], axis=1)

    @property
    def flux_lm(self) -> float:
        """Luminous flux leaving the luminaire, lm (scale factor applied)."""
        return self.scale * float(self.distribution.flux_lm)

    @property
    def size_m(self) -> float:
        """The luminaire's size for the splitting rule: the diagonal of its opening."""
        return float(np.linalg.norm(self.opening_m))

    def to_local(self, directions_world: np.ndarray) -> np.ndarray:
        """World directions (N, 3) -> local photometric directions."""
        return np.asarray(directions_world, np.float64) @ self.rotation

    def to_world(self, directions_local: np.ndarray) -> np.ndarray:
        return np.asarray(directions_local, np.float64) @ self.rotation.T

    def intensity_towards(self, directions_world: np.ndarray) -> np.ndarray:
        """Intensity (cd, scale applied) towards world unit directions (N, 3)."""
        return self.scale * self.distribution.intensity_cd(self.to_local(directions_world))


@dataclass(frozen=True)
class Scene:
    surfaces: Surfaces
    points: CalculationPoints
    luminaires: tuple[Luminaire, ...]

    def __post_init__(self):
        object.__setattr__(self, "luminaires", tuple(self.luminaires))

    @property
    def total_flux_lm(self) -> float:
        return float(sum(lum.flux_lm for lum in self.luminaires))
