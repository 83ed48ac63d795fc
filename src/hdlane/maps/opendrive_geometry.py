"""OpenDRIVE's curves as numbers: the plan view's geometries (``line``, ``arc``, ``spiral``,
``poly3``, ``paramPoly3``) evaluated at arc lengths, and the piecewise cubics every other profile
(elevation, superelevation, lane offset, widths, borders) is written in. A spiral's position and a
polynomial's arc length are integrated with 8-point Gauss-Legendre on pieces of at most 1 m
(exact to well below a millimetre); a polynomial's parameter is mapped to arc length by inverting
that integral, so whatever is placed along the road sits at its true distance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(8)


def eval_cubics(records: list[tuple[float, float, float, float, float]], s: np.ndarray,
                origin: float = 0.0) -> np.ndarray:
    """Piecewise cubic a + b ds + c ds² + d ds³; each record (start, a, b, c, d) holds from its
    start (``origin`` + start) to the next one's; before the first record the first one holds."""
    s = np.asarray(s, dtype=np.float64)
    if not records:
        return np.zeros_like(s)
    records = sorted(records, key=lambda r: r[0])
    starts = np.array([r[0] for r in records]) + origin
    k = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(records) - 1)
    coef = np.array([r[1:] for r in records])[k]
    ds = s - starts[k]
    return coef[:, 0] + ds * (coef[:, 1] + ds * (coef[:, 2] + ds * coef[:, 3]))


@dataclass(frozen=True)
class Geometry:
    """One planView record: starts at ``s`` in (x, y) with heading ``hdg``, ``length`` metres long."""

    s: float
    x: float
    y: float
    hdg: float
    length: float
    kind: str
    params: tuple[float, ...] = ()
    normalized: bool = False  # paramPoly3 with pRange="normalized"

    def local(self, ds: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, v, heading change) in the geometry's own frame at arc lengths ``ds`` from its start."""
        ds = np.clip(np.asarray(ds, dtype=np.float64), 0.0, self.length)
        if self.kind == "line":
            return ds, np.zeros_like(ds), np.zeros_like(ds)
        if self.kind == "arc":
            k = self.params[0]
            chord = ds * np.sinc(k * ds / (2 * np.pi))  # 2 sin(k ds / 2) / k, exact at k = 0
            return chord * np.cos(k * ds / 2), chord * np.sin(k * ds / 2), k * ds
        if self.kind == "spiral":
            c0, c1 = self.params
            rate = (c1 - c0) / self.length

            def heading(u):
                return c0 * u + 0.5 * rate * u * u

            u, v = _integrate_direction(heading, ds)
            return u, v, heading(ds)
        p = _arc_length_to_parameter(self, ds)
        u, v, du, dv = self._polynomial(p)
        return u, v, np.arctan2(dv, du)

    def _polynomial(self, p: np.ndarray):
        if self.kind == "poly3":
            a, b, c, d = self.params
            return p, a + p * (b + p * (c + p * d)), np.ones_like(p), b + p * (2 * c + 3 * d * p)
        au, bu, cu, du_, av, bv, cv, dv = self.params
        u = au + p * (bu + p * (cu + p * du_))
        v = av + p * (bv + p * (cv + p * dv))
        return u, v, bu + p * (2 * cu + 3 * du_ * p), bv + p * (2 * cv + 3 * dv * p)

    def speed(self, p: np.ndarray) -> np.ndarray:
        """|d(u, v)/dp| of a polynomial geometry."""
        _, _, du, dv = self._polynomial(p)
        return np.hypot(du, dv)

    def parameter_end(self) -> float:
        if self.kind == "paramPoly3":
            return 1.0 if self.normalized else self.length
        return self.length  # poly3: u runs at most as far as the arc length

    def evaluate(self, ds: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        u, v, dh = self.local(ds)
        c, s = np.cos(self.hdg), np.sin(self.hdg)
        return self.x + c * u - s * v, self.y + s * u + c * v, self.hdg + dh


def _gauss(a: np.ndarray, b: np.ndarray, f) -> np.ndarray:
    """∫ f from each ``a`` to each ``b`` (8-point Gauss-Legendre); ``f`` maps an array to an array."""
    a, b = np.asarray(a, dtype=np.float64)[:, None], np.asarray(b, dtype=np.float64)[:, None]
    x = 0.5 * (b - a) * (_GL_NODES + 1.0) + a
    return 0.5 * (b - a)[:, 0] * (f(x) @ _GL_WEIGHTS)


def _cumulative(grid: np.ndarray, f) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(_gauss(grid[:-1], grid[1:], f))])


def _integrate_direction(heading, ds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """∫₀^ds (cos θ(u), sin θ(u)) du for every ``ds`` (a spiral's position), on pieces ≤ 1 m."""
    end = float(ds.max(initial=0.0))
    grid = np.union1d(np.linspace(0.0, end, max(int(np.ceil(end)), 1) + 1), ds)
    u = _cumulative(grid, lambda t: np.cos(heading(t)))
    v = _cumulative(grid, lambda t: np.sin(heading(t)))
    idx = np.searchsorted(grid, ds)
    return u[idx], v[idx]


def _arc_length_to_parameter(geometry: Geometry, ds: np.ndarray) -> np.ndarray:
    """Parameter p at which a poly3 / paramPoly3 has run ``ds`` metres, by inverting its length:
    linear interpolation in a table with a node every ~5 cm of arc, then one Newton step."""
    n = max(int(np.ceil(geometry.length / 0.05)), 2)
    p_end = geometry.parameter_end()
    # (poly3: u = p never runs further than the arc length, since |d(u, v)/du| >= 1)
    grid = np.linspace(0.0, p_end, n + 1)
    arc = _cumulative(grid, geometry.speed)
    p = np.interp(ds, arc, grid)
    k = np.clip(np.searchsorted(grid, p, side="right") - 1, 0, len(grid) - 2)
    exact = arc[k] + _gauss(grid[k], p, geometry.speed)
    return p - (exact - ds) / np.maximum(geometry.speed(p), 1e-12)
