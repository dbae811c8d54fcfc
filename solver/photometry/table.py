"""A tabulated luminous intensity distribution: bilinear interpolation, exact flux, exact sampling.

Contract
--------
`TabulatedDistribution` implements the `Distribution` protocol of `base.py` for a
table of intensities (cd) on a grid of angles, as read from an IES LM-63 or
EULUMDAT file once every symmetry has been expanded:

* type C (`TabulatedDistribution(c_deg, gamma_deg, candela_cd)`): C in [0, 360)
  strictly increasing, periodic (the interval from the last plane to the first
  one + 360 is interpolated too), gamma strictly increasing within [0, 180];
* type B (`TabulatedDistribution.type_b(h_deg, v_deg, candela_cd)`): the IES
  type B web, kept in its own angles so that no resampling error is made. The
  direction of (H, V) in the photometric frame of `base.py` is

      d = (cos H sin V, -sin H, -cos H cos V):

  the B polar axis lies along local Y (the C90-C270 axis); V rotates the
  photometric plane about it (V = 0 contains the nadir, V > 0 tilts towards
  local +X = C0, so H = 0, V = 90 is the photometric horizontal C0 of type C);
  H is the angle in that plane towards the polar axis, positive towards -Y
  (C270: clockwise seen from above, as LM-63 defines type B horizontal angles).
  H = V = 0 is gamma = 0 (local -Z). See `ies.py` for the sources. The grid is a
  C-like grid in an orthogonally mapped frame (plane angle V, polar angle
  90 - H), so all the machinery below applies unchanged. V is periodic when it
  spans [-180, 180] (the V = 180 plane is then the V = -180 plane and is
  dropped), otherwise the intensity is zero outside [V_first, V_last].

Interpolation is bilinear in (plane angle, polar angle), in degrees. The polar
range is the measured range: the intensity is exactly 0 outside
[gamma_first, gamma_last] (a 0-90 table gives 0 above 90 deg, a 90-180 uplight
table 0 below). A pole row (polar angle exactly 0 or 180) is replaced by its mean
over the plane angle (trapezoid weights, so the mean of the piecewise-linear
function of C), which makes the interpolant single-valued at the pole; an
asymmetric pole row in a file is a measurement artefact.

Flux (`flux_lm`) is the exact integral of that interpolant over the sphere: in
the plane angle the bilinear form is linear, so the trapezoid rule is exact; in
the polar angle each zone contributes the analytic integral of a linear function
times sin(gamma) (zonal method with exact weights, see `_zone_weights`).

Sampling (`sample_directions`) draws directions with density exactly
I / flux_lm: a cell is picked with probability proportional to an upper bound
(largest corner value x the cell's solid angle), a direction is drawn uniformly in
solid angle inside the cell (uniform plane angle, uniform cos(polar angle)) and
accepted with probability I / largest corner value. The rejection loop is
vectorised (oversampled batches) and deterministic for a given numpy Generator.

References: IES LM-63-2002/2019 (web of angles), CIE 121-1996 (C-gamma and B-beta
systems), IES LM-75 (goniophotometer types); the zonal-constant method of the IES
Lighting Handbook is replaced here by the exact integral of the interpolant.
"""

from __future__ import annotations

import numpy as np

from .base import PhotometryError

#: local direction = _B_TO_LOCAL @ native direction, where the native frame of a type B table is
#: C-like with plane angle V and polar angle 90 - H: native (cos H cos V, cos H sin V, -sin H)
#: -> local (cos H sin V, -sin H, -cos H cos V). Orthogonal (a reflection, det -1): solid angles,
#: hence flux and sampling densities, are preserved.
_B_TO_LOCAL = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])


def _zone_weights(polar_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact weights of a linear function times sin(theta) over each zone [a, b].

    For f linear from f(a) to f(b): integral_a^b f sin = w_lo f(a) + w_hi f(b), with
    S0 = cos a - cos b and S1 = integral of ((t - a) / h) sin t = (sin b - sin a - h cos b) / h.
    """
    t = np.radians(polar_deg)
    a, b = t[:-1], t[1:]
    h = b - a
    s0 = np.cos(a) - np.cos(b)
    s1 = (np.sin(b) - np.sin(a) - h * np.cos(b)) / h
    return s0 - s1, s1


def _strictly_increasing(name: str, a: np.ndarray) -> None:
    if a.size > 1 and np.any(np.diff(a) <= 0.0):
        i = int(np.argmax(np.diff(a) <= 0.0))
        raise PhotometryError(f"{name} must be strictly increasing: {a[i]!r} is followed by {a[i + 1]!r}")


class TabulatedDistribution:
    """Intensities (cd) on a grid of angles; see the module docstring for the full contract."""

    kind = "table"

    def __init__(self, c_deg, gamma_deg, candela_cd, *, name: str = ""):
        # private copies: a distribution is shared by luminaires and must not change under them
        c = np.array(c_deg, dtype=np.float64).reshape(-1)
        g = np.array(gamma_deg, dtype=np.float64).reshape(-1)
        v = np.array(candela_cd, dtype=np.float64)
        if c.size < 1 or g.size < 2:
            raise PhotometryError(
                f"a type C table needs at least 1 C-plane and 2 gamma angles, got {c.size} and {g.size}"
            )
        if not np.all(np.isfinite(c)) or c[0] < 0.0 or c[-1] >= 360.0:
            raise PhotometryError("C angles must lie in [0, 360) (expand the 360 plane into 0)")
        if not np.all(np.isfinite(g)) or g[0] < 0.0 or g[-1] > 180.0:
            raise PhotometryError(f"gamma angles must lie in [0, 180], got {g[0]!r} .. {g[-1]!r}")
        _strictly_increasing("C angles", c)
        _strictly_increasing("gamma angles", g)
        self.system = "C"
        self.name = str(name)
        self.c_deg = c
        self.gamma_deg = g
        self._setup(c, g, v, periodic=True, rotation=None)
        #: the table as used (pole rows averaged)
        self.candela_cd = self._values[: c.size]

    @classmethod
    def type_b(cls, h_deg, v_deg, candela_cd, *, name: str = "") -> "TabulatedDistribution":
        """An IES type B web: candela_cd[i, j] at horizontal angle h_deg[i], vertical angle v_deg[j]."""
        h = np.array(h_deg, dtype=np.float64).reshape(-1)
        v = np.array(v_deg, dtype=np.float64).reshape(-1)
        vals = np.array(candela_cd, dtype=np.float64)
        if h.size < 2 or v.size < 2:
            raise PhotometryError(
                f"a type B table needs at least 2 horizontal and 2 vertical angles, got {h.size} and {v.size}"
            )
        if vals.shape != (h.size, v.size):
            raise PhotometryError(
                f"candela table shape {vals.shape} != (n_horizontal, n_vertical) = {(h.size, v.size)}"
            )
        if not np.all(np.isfinite(h)) or h[0] < -90.0 or h[-1] > 90.0:
            raise PhotometryError(
                f"type B horizontal angles must lie in [-90, 90], got {h[0]!r} .. {h[-1]!r}"
            )
        if not np.all(np.isfinite(v)) or v[0] < -180.0 or v[-1] > 180.0:
            raise PhotometryError(
                f"type B vertical angles must lie in [-180, 180], got {v[0]!r} .. {v[-1]!r}"
            )
        _strictly_increasing("type B horizontal angles", h)
        _strictly_increasing("type B vertical angles", v)
        self = cls.__new__(cls)
        self.system = "B"
        self.name = str(name)
        self.h_deg = h
        self.v_deg = v
        periodic = bool(v[0] == -180.0 and v[-1] == 180.0)
        plane, table = v, vals.T  # native rows: V planes, columns: polar angle 90 - H
        if periodic:
            if not np.allclose(table[0], table[-1], rtol=1e-9, atol=1e-12):
                raise PhotometryError("type B planes V = -180 and V = 180 are the same half-plane but differ")
            plane, table = plane[:-1], table[:-1]
        # polar angle 90 - H must increase: reverse the H order
        self._setup(plane, (90.0 - h)[::-1], table[:, ::-1], periodic=periodic, rotation=_B_TO_LOCAL)
        # the table as used (pole rows averaged), back in the (H, V) order; when periodic the
        # wrap row of the native table is the V = 180 plane, so v.size rows cover every V
        self.candela_cd = np.ascontiguousarray(self._values[: v.size, ::-1].T)
        for a in (self.h_deg, self.v_deg, self.candela_cd):
            a.setflags(write=False)
        return self

    # -- construction ---------------------------------------------------------------------------

    def _setup(self, plane, polar, values, *, periodic: bool, rotation) -> None:
        if values.shape != (plane.size, polar.size):
            raise PhotometryError(
                f"candela table shape {values.shape} != (n_planes, n_polar) = {(plane.size, polar.size)}"
            )
        if not np.all(np.isfinite(values)):
            raise PhotometryError("candela table contains NaN or infinite values")
        if np.any(values < 0.0):
            raise PhotometryError(f"candela table contains a negative intensity ({values.min()!r} cd)")
        if not periodic and plane.size < 2:
            raise PhotometryError("a table bounded in its plane angle needs at least 2 planes")
        values = values.copy()
        if periodic:
            plane_ext = np.append(plane, plane[0] + 360.0)
            values_ext = np.vstack([values, values[:1]])
        else:
            plane_ext, values_ext = plane.copy(), values
        dp = np.diff(plane_ext)
        # poles: every plane meets there, so the row must be single-valued (mean of the
        # piecewise-linear function of the plane angle, i.e. trapezoid weights)
        for j in (0, polar.size - 1):
            if polar[j] in (0.0, 180.0):
                row = values_ext[:, j]
                if np.any(row != row[0]):
                    mean = float(np.sum(dp * (row[:-1] + row[1:]) / 2.0) / np.sum(dp))
                    values_ext[:, j] = mean
        self._periodic = periodic
        self._rotation = rotation
        self._plane = plane_ext
        self._polar = np.asarray(polar, np.float64)
        self._values = values_ext
        self._flat = values_ext.ravel()
        self._n_polar = self._polar.size
        self._dp = dp
        self._dt = np.diff(self._polar)
        # exact flux of each cell of the bilinear interpolant
        w_lo, w_hi = _zone_weights(self._polar)
        dp_rad = np.radians(dp)[:, None]
        lo = 0.5 * (values_ext[:-1, :-1] + values_ext[1:, :-1])
        hi = 0.5 * (values_ext[:-1, 1:] + values_ext[1:, 1:])
        self._cell_flux = dp_rad * (w_lo[None, :] * lo + w_hi[None, :] * hi)
        self._flux = float(self._cell_flux.sum())
        if not self._flux > 0.0:
            raise PhotometryError("the table emits no light (every intensity is zero)")
        # rejection bound of each cell: largest corner x solid angle
        corners = np.maximum(
            np.maximum(values_ext[:-1, :-1], values_ext[1:, :-1]),
            np.maximum(values_ext[:-1, 1:], values_ext[1:, 1:]),
        )
        cos_t = np.cos(np.radians(self._polar))
        omega = dp_rad * (cos_t[:-1] - cos_t[1:])[None, :]
        self._cell_max = corners.ravel()
        bound = (corners * omega).ravel()
        self._bound_cdf = np.cumsum(bound)
        self._accept_rate = self._flux / float(self._bound_cdf[-1])
        self._cos_t = cos_t
        # inversion sampling (directions_from_uniforms): cells by their exact flux, then
        # uniform in solid angle within the cell
        self._flux_cdf = np.cumsum(self._cell_flux.ravel())
        self._omega = omega.ravel()
        for a in (self._plane, self._polar, self._values, self._flat, plane, polar):
            a.setflags(write=False)

    # -- protocol -------------------------------------------------------------------------------

    @property
    def flux_lm(self) -> float:
        """Total luminous flux, lm: the exact integral of the interpolated intensity."""
        return self._flux

    def _native(self, directions_local: np.ndarray) -> np.ndarray:
        d = np.asarray(directions_local, dtype=np.float64).reshape(-1, 3)
        return d if self._rotation is None else d @ self._rotation

    def _bilinear(self, i, j, u, t) -> np.ndarray:
        # flat indices: one 1-D gather per corner is several times faster than 2-D fancy indexing
        v = self._flat
        k = i * self._n_polar + j
        row = k + self._n_polar
        lo = (1.0 - u) * v.take(k) + u * v.take(row)
        hi = (1.0 - u) * v.take(k + 1) + u * v.take(row + 1)
        return lo + t * (hi - lo)

    def intensity_cd(self, directions_local) -> np.ndarray:
        d = self._native(directions_local)
        plane = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
        polar = np.degrees(np.arccos(np.clip(-d[:, 2], -1.0, 1.0)))
        p0 = self._plane[0]
        if self._periodic:
            plane = np.mod(plane - p0, 360.0) + p0
            inside = np.ones(plane.shape, dtype=bool)
        else:
            inside = (plane >= p0) & (plane <= self._plane[-1])
        inside &= (polar >= self._polar[0]) & (polar <= self._polar[-1])
        i = np.clip(np.searchsorted(self._plane, plane, side="right") - 1, 0, self._dp.size - 1)
        j = np.clip(np.searchsorted(self._polar, polar, side="right") - 1, 0, self._dt.size - 1)
        u = np.clip((plane - self._plane[i]) / self._dp[i], 0.0, 1.0)
        t = np.clip((polar - self._polar[j]) / self._dt[j], 0.0, 1.0)
        return np.where(inside, self._bilinear(i, j, u, t), 0.0)

    def pdf_per_sr(self, directions_local) -> np.ndarray:
        return self.intensity_cd(directions_local) / self._flux

    def _candidates(self, r_cell, r_plane, r_polar, r_accept):
        """Rejection candidates from four arrays of uniforms of one shape: (plane cell, cos of the
        polar angle, interpolated intensity, accepted), elementwise (any batch of candidates gives
        each the same values); `_directions` makes the accepted ones' directions."""
        cell = np.searchsorted(self._bound_cdf, r_cell * self._bound_cdf[-1], side="right")
        cell = np.minimum(cell, self._bound_cdf.size - 1)
        i, j = np.divmod(cell, self._dt.size)
        cos_polar = self._cos_t[j] - r_polar * (self._cos_t[j] - self._cos_t[j + 1])
        polar = np.degrees(np.arccos(np.clip(cos_polar, -1.0, 1.0)))
        t = np.clip((polar - self._polar[j]) / self._dt[j], 0.0, 1.0)
        value = self._bilinear(i, j, r_plane, t)
        return i, cos_polar, value, r_accept * self._cell_max[cell] < value

    def _directions(self, i, r_plane, cos_polar) -> np.ndarray:
        """(N, 3) native directions of candidates (plane cell i, its uniform, cos polar)."""
        plane = np.radians(self._plane[i] + r_plane * self._dp[i])
        sp = np.sqrt(np.maximum(0.0, 1.0 - cos_polar * cos_polar))
        return np.stack([sp * np.cos(plane), sp * np.sin(plane), -cos_polar], axis=1)

    def _batch_size(self, need: int) -> int:
        # expected acceptance is flux / total bound; oversample so one batch usually suffices
        return int(need / self._accept_rate * 1.1) + 64

    def _fill(self, rng: np.random.Generator, out: np.ndarray, out_i: np.ndarray, filled: int) -> None:
        """Fill out[filled:] (native directions) and out_i (intensities) by rejection from rng."""
        n = out.shape[0]
        while filled < n:
            need = n - filled
            m = self._batch_size(need)
            r_cell, r_plane, r_polar, r_accept = rng.random(m), rng.random(m), rng.random(m), rng.random(m)
            i, cos_polar, value, ok = self._candidates(r_cell, r_plane, r_polar, r_accept)
            keep = np.flatnonzero(ok)[:need]
            k = keep.size
            out[filled : filled + k] = self._directions(i[keep], r_plane[keep], cos_polar[keep])
            out_i[filled : filled + k] = value[keep]
            filled += k

    def sample_directions(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        n = int(n)
        out, out_i = np.empty((n, 3)), np.empty(n)
        self._fill(rng, out, out_i, 0)
        if self._rotation is not None:
            out = out @ self._rotation.T
        return out, out_i / self._flux

    def sample_directions_each(self, rngs, n: int) -> tuple[np.ndarray, np.ndarray]:
        """`sample_directions(rng, n)` for each generator of `rngs`, stacked ((len(rngs) n, 3),
        (len(rngs) n,)): the same directions, each stream drawn as that call draws it, but the
        first (usually only) rejection round of all streams in one vectorised pass (a floor's
        hundred copies of one luminaire: one pass instead of a hundred small ones)."""
        n, rows = int(n), len(rngs)
        out, out_i = np.empty((rows, n, 3)), np.empty((rows, n))
        if rows and n:
            m = self._batch_size(n)
            # rng.random(4 m) is rng.random(m) four times over (one double per draw)
            r = np.stack([rng.random(4 * m) for rng in rngs]).reshape(rows, 4, m)
            i, cos_polar, value, ok = self._candidates(r[:, 0], r[:, 1], r[:, 2], r[:, 3])
            keep = ok & (np.cumsum(ok, axis=1) <= n)  # each row's first n accepted candidates
            got = keep.sum(axis=1)
            d = self._directions(i[keep], r[:, 1][keep], cos_polar[keep])  # row after row
            v = value[keep]
            if np.all(got == n):
                out[:], out_i[:] = d.reshape(rows, n, 3), v.reshape(rows, n)
            else:  # rare: a row short of n after the first round goes on as sample_directions does
                first = np.concatenate([[0], np.cumsum(got)])
                for k in range(rows):
                    out[k, : got[k]], out_i[k, : got[k]] = d[first[k] : first[k + 1]], v[first[k] : first[k + 1]]
                    self._fill(rngs[k], out[k], out_i[k], int(got[k]))
        out, out_i = out.reshape(-1, 3), out_i.reshape(-1)
        if self._rotation is not None:
            out = out @ self._rotation.T
        return out, out_i / self._flux

    def directions_from_uniforms(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Directions and pdf (1/sr) from points u (n, 2) of the unit square, by inversion.

        u[:, 0] picks a cell in proportion to its exact flux and, rescaled within the cell's
        share, the plane angle inside it; u[:, 1] the cosine of the polar angle. So the pdf
        is piecewise constant, (cell flux / flux) / (cell solid angle), and I / pdf varies
        within a cell (up to a few times on steep tables): unlike `sample_directions` the
        weights are not all equal, but
        stratified u give stratified directions (no rejection breaks the correspondence).
        """
        u = np.asarray(u, np.float64).reshape(-1, 2)
        cdf = self._flux_cdf
        x = u[:, 0] * cdf[-1]
        cell = np.minimum(np.searchsorted(cdf, x, side="right"), cdf.size - 1)
        # skip empty cells a rounding may land on (searchsorted side=right never picks one
        # of zero width unless x is exactly at its edge)
        share = self._cell_flux.ravel()
        below = np.where(cell > 0, cdf[cell - 1], 0.0)
        frac = np.clip((x - below) / np.where(share[cell] > 0.0, share[cell], 1.0), 0.0, 1.0)
        i, j = np.divmod(cell, self._dt.size)
        plane = np.radians(self._plane[i] + frac * self._dp[i])
        cp = self._cos_t[j] - u[:, 1] * (self._cos_t[j] - self._cos_t[j + 1])
        sp = np.sqrt(np.maximum(0.0, 1.0 - cp * cp))
        out = np.stack([sp * np.cos(plane), sp * np.sin(plane), -cp], axis=1)
        if self._rotation is not None:
            out = out @ self._rotation.T
        pdf = share[cell] / cdf[-1] / self._omega[cell]
        return out, pdf

    # -- serialisation ---------------------------------------------------------------------------

    def to_arrays(self) -> dict[str, np.ndarray]:
        if self.system == "B":
            angles = {"h_deg": self.h_deg.copy(), "v_deg": self.v_deg.copy()}
        else:
            angles = {"c_deg": self.c_deg.copy(), "gamma_deg": self.gamma_deg.copy()}
        return {
            "kind": np.array("table"),
            "system": np.array(self.system),
            "name": np.array(self.name),
            **angles,
            "candela_cd": np.array(self.candela_cd, dtype=np.float64),
        }

    @classmethod
    def from_arrays(cls, arrays: dict) -> "TabulatedDistribution":
        system = str(np.asarray(arrays.get("system", "C")))
        name = str(np.asarray(arrays.get("name", "")))
        if system == "B":
            return cls.type_b(arrays["h_deg"], arrays["v_deg"], arrays["candela_cd"], name=name)
        if system == "C":
            return cls(arrays["c_deg"], arrays["gamma_deg"], arrays["candela_cd"], name=name)
        raise PhotometryError(f"unknown photometric system {system!r} in a 'table' distribution")

    def __repr__(self) -> str:
        return (
            f"TabulatedDistribution(system={self.system!r}, name={self.name!r}, "
            f"table={self.candela_cd.shape}, flux_lm={self._flux:.6g})"
        )
