"""The ground under the character: a height field ``y = h(x, z)``.

A :class:`HeightField` is either a regular grid of heights (sampled bilinearly) or an
analytic function (:meth:`HeightField.waves`, a sum of sines; :meth:`HeightField.flat`);
both give heights and unit normals at any ``(x, z)`` and a triangle mesh for drawing.
"""
from __future__ import annotations

import numpy as np

from animlib._validate import as_float_array

__all__ = ["HeightField"]

#: Most grid nodes :meth:`HeightField.mesh` builds (a clear error instead of gigabytes).
MAX_MESH_NODES = 4_000_000


class HeightField:
    """Heights ``y = h(x, z)`` on a regular grid, bilinear between the nodes.

    Parameters
    ----------
    x : array_like, shape (NX,)
        Strictly increasing grid coordinates along x (``NX >= 2``).
    z : array_like, shape (NZ,)
        Strictly increasing grid coordinates along z (``NZ >= 2``).
    heights : array_like, shape (NX, NZ)
        ``heights[i, k]`` is the ground's y at ``(x[i], z[k])``.

    Outside the grid the border heights continue (the ground is clamped, not
    extrapolated). Use :meth:`waves` or :meth:`flat` for analytic ground.

    Raises
    ------
    ValueError
        On non-finite values, coordinates that are not strictly increasing, fewer
        than two nodes along an axis, or heights of the wrong shape.

    Examples
    --------
    >>> g = HeightField([0, 1], [0, 1], [[0, 0], [1, 1]])
    >>> float(g.heights(0.5, 0.3))
    0.5
    """

    def __init__(self, x, z, heights):
        xs = as_float_array(x, "x")
        zs = as_float_array(z, "z")
        for name, a in (("x", xs), ("z", zs)):
            if a.ndim != 1 or len(a) < 2:
                raise ValueError(f"{name}: expected at least 2 grid coordinates, shape (N,), "
                                 f"got shape {a.shape}")
            bad = np.flatnonzero(np.diff(a) <= 0)
            if bad.size:
                i = int(bad[0]) + 1
                raise ValueError(f"{name}: must be strictly increasing; [{i}] is "
                                 f"{float(a[i])!r} after {float(a[i - 1])!r}")
        h = as_float_array(heights, "heights")
        if h.shape != (len(xs), len(zs)):
            raise ValueError(f"heights: expected shape ({len(xs)}, {len(zs)}) for the x and z "
                             f"grids, got {h.shape}")
        self.x, self.z, self.grid = xs, zs, h
        self._fn = None
        self.extent = ((float(xs[0]), float(xs[-1])), (float(zs[0]), float(zs[-1])))
        self.description = f"grid {len(xs)}×{len(zs)}"

    # -- analytic grounds ----------------------------------------------------------
    @classmethod
    def _analytic(cls, fn, grad, extent, description) -> "HeightField":
        g = cls.__new__(cls)
        g.x = g.z = g.grid = None
        g._fn, g._grad = fn, grad
        g.extent = extent
        g.description = description
        return g

    @classmethod
    def flat(cls, height: float = 0.0, *, extent=((-300.0, 300.0), (-300.0, 300.0))):
        """A level ground at ``y = height``.

        Parameters
        ----------
        height : float
            Model units.
        extent : ((xmin, xmax), (zmin, zmax)), keyword-only
            The part drawn by :meth:`mesh` (the ground itself is unbounded).

        Returns
        -------
        HeightField
        """
        h = float(as_float_array(height, "height"))
        ext = _extent(extent)
        return cls._analytic(lambda x, z: np.full(np.broadcast(x, z).shape, h),
                             lambda x, z: (np.zeros(np.broadcast(x, z).shape),) * 2,
                             ext, f"flat at {h:g}")

    @classmethod
    def waves(cls, amplitude: float = 6.0, wavelength: float = 160.0, *,
              direction: float = 0.3, cross: float = 0.5, height: float = 0.0,
              extent=((-300.0, 300.0), (-300.0, 300.0))) -> "HeightField":
        """Rolling ground: two crossed sine waves.

        ``h(x, z) = height + A [sin(k u) + c · sin(1.7 k v + 1)] / (1 + c)`` with
        ``k = 2π / wavelength``, ``u`` the coordinate along ``direction`` (radians
        from +z towards +x) and ``v`` across it, ``c = cross``: the heights stay in
        ``height ± A``.

        Parameters
        ----------
        amplitude : float
            ``A >= 0`` (model units; the Fox's leg is about 45 long).
        wavelength : float
            Of the main wave (``> 0``, model units).
        direction : float, keyword-only
            Direction of the main wave's crests' normal (radians from +z towards +x).
        cross : float, keyword-only
            Relative amplitude of the cross wave (``>= 0``).
        height : float, keyword-only
            Mean height.
        extent : ((xmin, xmax), (zmin, zmax)), keyword-only
            The part drawn by :meth:`mesh`.

        Returns
        -------
        HeightField

        Raises
        ------
        ValueError
            On a negative amplitude or cross, a non-positive wavelength or non-finite
            values.
        """
        a = float(as_float_array(amplitude, "amplitude"))
        lam = float(as_float_array(wavelength, "wavelength"))
        th = float(as_float_array(direction, "direction"))
        c = float(as_float_array(cross, "cross"))
        h0 = float(as_float_array(height, "height"))
        if a < 0:
            raise ValueError(f"amplitude: expected a value >= 0, got {a!r}")
        if lam <= 0:
            raise ValueError(f"wavelength: expected a length > 0, got {lam!r}")
        if c < 0:
            raise ValueError(f"cross: expected a value >= 0, got {c!r}")
        k = 2 * np.pi / lam
        s, co = np.sin(th), np.cos(th)
        amp = a / (1 + c)

        def fn(x, z):
            u, v = s * x + co * z, co * x - s * z
            return h0 + amp * (np.sin(k * u) + c * np.sin(1.7 * k * v + 1.0))

        def grad(x, z):
            u, v = s * x + co * z, co * x - s * z
            du = amp * k * np.cos(k * u)
            dv = amp * c * 1.7 * k * np.cos(1.7 * k * v + 1.0)
            return du * s + dv * co, du * co - dv * s      # dh/dx, dh/dz

        return cls._analytic(fn, grad, _extent(extent),
                             f"waves A={a:g} λ={lam:g}")

    # -- queries -------------------------------------------------------------------
    def _xz(self, x, z):
        x = as_float_array(x, "x")
        z = as_float_array(z, "z")
        try:
            np.broadcast_shapes(x.shape, z.shape)
        except ValueError:
            raise ValueError(f"x, z: shapes {x.shape} and {z.shape} do not broadcast") from None
        return x, z

    def _cells(self, x, z):
        gx, gz = self.x, self.z
        i = np.clip(np.searchsorted(gx, x, side="right") - 1, 0, len(gx) - 2)
        k = np.clip(np.searchsorted(gz, z, side="right") - 1, 0, len(gz) - 2)
        hx = gx[i + 1] - gx[i]
        hz = gz[k + 1] - gz[k]
        u = np.clip((x - gx[i]) / hx, 0.0, 1.0)
        v = np.clip((z - gz[k]) / hz, 0.0, 1.0)
        g = self.grid
        return i, k, u, v, hx, hz, g[i, k], g[i + 1, k], g[i, k + 1], g[i + 1, k + 1]

    def heights(self, x, z) -> np.ndarray:
        """The ground's height under points ``(x, z)``.

        Parameters
        ----------
        x, z : array_like, shape (...)
            World coordinates (model units); the shapes broadcast.

        Returns
        -------
        ndarray, shape (...)
            ``y`` of the ground (bilinear on a grid, clamped at its border).

        Raises
        ------
        ValueError
            On non-finite coordinates or shapes that do not broadcast.
        """
        x, z = self._xz(x, z)
        return self._heights(x, z)

    def _heights(self, x, z):
        if self._fn is not None:
            return self._fn(x, z)
        _, _, u, v, _, _, h00, h10, h01, h11 = self._cells(x, z)
        return (1 - u) * ((1 - v) * h00 + v * h01) + u * ((1 - v) * h10 + v * h11)

    def normals(self, x, z) -> np.ndarray:
        """Unit upward normals of the ground at ``(x, z)``: ``(−∂h/∂x, 1, −∂h/∂z) / |·|``.

        Parameters
        ----------
        x, z : array_like, shape (...)

        Returns
        -------
        ndarray, shape (..., 3)
            With ``y > 0``. On a grid, the bilinear patch's gradient (outside the grid
            the clamped ground is level across the border).
        """
        x, z = self._xz(x, z)
        if self._fn is not None:
            gx, gz = self._grad(x, z)
        else:
            _, _, u, v, hx, hz, h00, h10, h01, h11 = self._cells(x, z)
            inx = (x >= self.x[0]) & (x <= self.x[-1])
            inz = (z >= self.z[0]) & (z <= self.z[-1])
            gx = np.where(inx, ((1 - v) * (h10 - h00) + v * (h11 - h01)) / hx, 0.0)
            gz = np.where(inz, ((1 - u) * (h01 - h00) + u * (h11 - h10)) / hz, 0.0)
        gx, gz = np.broadcast_arrays(gx, gz)
        n = np.stack([-gx, np.ones_like(gx), -gz], axis=-1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def normal(self, x, z) -> np.ndarray:
        """Alias of :meth:`normals` (the plan's name).

        Parameters
        ----------
        x, z : array_like, shape (...)

        Returns
        -------
        ndarray, shape (..., 3)
        """
        return self.normals(x, z)

    def mesh(self, resolution: float | None = None, *, extent=None):
        """A triangle mesh of the ground for drawing.

        Parameters
        ----------
        resolution : float, optional
            Spacing of the nodes (model units); default the grid's own nodes, or
            1/60 of the extent's larger side for analytic ground.
        extent : ((xmin, xmax), (zmin, zmax)), keyword-only, optional
            Default :attr:`extent`.

        Returns
        -------
        vertices : ndarray, shape (M, 3)
            ``(x, h(x, z), z)``.
        faces : ndarray of int, shape (F, 3)
            Triangles, counter-clockwise seen from above (normals up).

        Raises
        ------
        ValueError
            On a non-positive resolution, or one that would build more than
            :data:`MAX_MESH_NODES` nodes.
        """
        ext = self.extent if extent is None else _extent(extent)
        if resolution is None and self.grid is not None and extent is None:
            gx, gz = self.x, self.z
        else:
            (x0, x1), (z0, z1) = ext
            res = max(x1 - x0, z1 - z0) / 60.0 if resolution is None else float(
                as_float_array(resolution, "resolution"))
            if not res > 0:
                raise ValueError(f"resolution: expected a spacing > 0, got {resolution!r}")
            nx, nz = int(np.ceil((x1 - x0) / res)) + 1, int(np.ceil((z1 - z0) / res)) + 1
            if nx * nz > MAX_MESH_NODES:
                raise ValueError(f"resolution: {res:g} gives {nx}×{nz} nodes, more than "
                                 f"MAX_MESH_NODES = {MAX_MESH_NODES}")
            gx, gz = np.linspace(x0, x1, max(nx, 2)), np.linspace(z0, z1, max(nz, 2))
        X, Z = np.meshgrid(gx, gz, indexing="ij")
        verts = np.stack([X, self._heights(X, Z), Z], axis=-1).reshape(-1, 3)
        nx, nz = len(gx), len(gz)
        ids = np.arange(nx * nz).reshape(nx, nz)
        a, b = ids[:-1, :-1].ravel(), ids[1:, :-1].ravel()
        c, d = ids[:-1, 1:].ravel(), ids[1:, 1:].ravel()
        # (x, z) -> (x+1, z) -> (x, z+1): counter-clockwise seen from +y is a -> c -> b
        faces = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])
        return verts, faces

    def __repr__(self) -> str:
        return f"HeightField({self.description})"


def _extent(extent):
    e = as_float_array(extent, "extent")
    if e.shape != (2, 2) or not (e[0, 0] < e[0, 1] and e[1, 0] < e[1, 1]):
        raise ValueError(f"extent: expected ((xmin, xmax), (zmin, zmax)) with min < max, "
                         f"got {extent!r}")
    return ((float(e[0, 0]), float(e[0, 1])), (float(e[1, 0]), float(e[1, 1])))
