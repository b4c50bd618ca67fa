"""
The RUL pipeline of the paper's Fig. RUL_cal, from load history to tool RUL.

Load history -> conditioning (:mod:`conditioning`: low-pass below f1 / 4, fixed grid,
zero ends) -> FEA stress history -> stress measure (:mod:`measure`: signed surface
stress) -> rainflow -> Basquin / Miner -> element RUL -> tool RUL
(eta* = min_i (1 / D_i - 1)).

:class:`ToolModel` holds everything that is computed once per tool and mesh (mesh, load
mapper, unit-load response basis, cached on disk); :func:`estimate_rul` is the per-episode
call. :func:`direct_stress_history` is the reference path (one solve per sample) that the
fast path must agree with.
"""

from dataclasses import dataclass, field
import math
import pathlib
from typing import Optional

from lifespan_fea import measure as measures
from lifespan_fea.conditioning import conditioning_matrix, ConditioningConfig
from lifespan_fea.damage import (all_damage, bound_from_extent, DamageConfig, max_damage,
                                 rul_from_damage)
from lifespan_fea.fea import edge_shape, LoadMapper, LoadMapperConfig, Placement, PlaneStressModel
from lifespan_fea.mesh import Mesh, mesh_tool, MeshConfig
from lifespan_fea.modal import natural_frequencies
from lifespan_fea.response import cache_key, ResponseBasis
from lifespan_tools.history import LoadHistory
from lifespan_tools.tool import load_tool, Tool
import numpy as np
import scipy.sparse as sp


@dataclass(frozen=True)
class FeaConfig:
    """
    Everything that decides an FEA result besides the tool and the loads.

    :param measure: the stress rainflow counts: ``'signed'`` (surface tangential stress,
        critical-plane normal stress inside; the default) or ``'von_mises'``.
    """

    mesh: MeshConfig = field(default_factory=MeshConfig)
    loads: LoadMapperConfig = field(default_factory=LoadMapperConfig)
    damage: DamageConfig = field(default_factory=DamageConfig)
    conditioning: ConditioningConfig = field(default_factory=ConditioningConfig)
    measure: str = 'signed'

    def __post_init__(self):
        if self.measure not in measures.MEASURES:
            raise ValueError('measure must be one of %s, got %r'
                             % (measures.MEASURES, self.measure))


@dataclass(frozen=True)
class RulResult:
    """
    One episode's RUL estimate.

    :param rul: tool RUL eta* (executions left); +inf when the history does no damage.
    :param max_damage: Miner damage D of the weakest element for this history.
    :param weakest_element: index of that element (-1 when nothing is damaged).
    :param weakest_point: its stress point (x, y), tool frame, m ((0, 0) if none): the
        mid-point of its outline edge, or its centroid inside the plate.
    :param element_damage: damage of every element, only when asked for (else None).
    :param n_rainflow: elements on which full rainflow ran.
    :param out_of_plane_fraction: share of force magnitude normal to the plate (dropped).
    """

    rul: float
    max_damage: float
    weakest_element: int
    weakest_point: tuple
    element_damage: Optional[np.ndarray]
    n_rainflow: int
    out_of_plane_fraction: float


class ToolModel:
    """
    A tool prepared for fast RUL estimates.

    :param tool: the validated tool.
    :param config: mesh, load-placement and damage options.
    :param cache_dir: where unit-load responses are cached (None: no disk cache).
    :param precompute: compute (or load) the outline responses now.
    """

    def __init__(self, tool: Tool, config: FeaConfig = FeaConfig(),
                 cache_dir: Optional[pathlib.Path] = None, precompute: bool = True):
        self.tool = tool
        self.config = config
        self.mesh: Mesh = mesh_tool(tool, config.mesh)
        self.mapper = LoadMapper(self.mesh, tool.mount, config.loads)
        self.functionals = measures.outline_functionals(self.mesh)
        self.stress_points = self.mesh.stress_points
        self.basis = ResponseBasis(self.mesh, lambda: PlaneStressModel(self.mesh, tool.material),
                                   measures.metrics(self.mesh, config.measure))
        self._frequencies = None
        self.cache_path = None
        if cache_dir is not None:
            key = cache_key(tool.content_hash, config.mesh.key(), config.measure)
            self.cache_path = pathlib.Path(cache_dir) / ('%s-%s.npz' % (tool.name, key))
        self.loaded_from_cache = False
        self.cache_error = ''
        if precompute:
            self.prepare()

    @classmethod
    def from_id(cls, tool: str, config: FeaConfig = FeaConfig(),
                cache_dir: Optional[pathlib.Path] = None) -> 'ToolModel':
        """Build from a built-in id or a tool YAML path."""
        return cls(load_tool(tool), config, cache_dir)

    def prepare(self) -> None:
        """
        Load the outline responses from the cache, or compute and cache them.

        The natural frequencies (the conditioning's cutoff limit) are computed here too, at
        preparation rather than at the first estimate.
        """
        if not self.config.conditioning.raw:
            self.frequencies_hz
        if self.cache_path is not None and self.basis.load(self.cache_path):
            self.loaded_from_cache = True
            return
        self.basis.precompute_outline()
        if self.cache_path is not None:
            try:
                self.basis.save(self.cache_path)
            except OSError as exc:       # an unwritable cache costs time, not the answer
                self.cache_error = '%s: cannot write the cache: %s' % (self.cache_path, exc)

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Return the first three in-plane natural frequencies, Hz (computed once)."""
        if self._frequencies is None:
            self._frequencies = natural_frequencies(self.mesh, self.tool.material, 3)
        return self._frequencies

    @property
    def cutoff_hz(self) -> float:
        """Return the low-pass cutoff in use: the configured one, at most f1 / 4."""
        return float(min(self.config.conditioning.cutoff_hz, 0.25 * self.frequencies_hz[0]))

    def conditioning(self, history: LoadHistory):
        """Return ``(C, grid)`` of the configured conditioning, or (None, time) if raw."""
        cfg = self.config.conditioning
        if cfg.raw:
            return None, history.time
        return conditioning_matrix(history.time, self.cutoff_hz, cfg.resample_hz)

    def _contacts(self, history: LoadHistory):
        """Per-contact nodes (L, 6) and nodal weights (L, 6) (unused slots weigh 0)."""
        return self.mapper.nodal_weights(history.point[:, :2])

    def load_matrix(self, history: LoadHistory, nodes=None, w=None):
        """Sparse (T, k) W and the k basis rows it uses: stresses = W @ table[rows]."""
        if nodes is None:
            nodes, w = self._contacts(history)
        dofs = np.concatenate([2 * nodes, 2 * nodes + 1], axis=1)
        coef = np.concatenate([history.force[:, 0:1] * w, history.force[:, 1:2] * w], axis=1)
        used = coef != 0.0
        rows = np.repeat(history.sample, 12).reshape(-1, 12)[used]
        cols = self.basis.row_index(dofs[used])
        uniq, local = np.unique(cols, return_inverse=True)
        mat = sp.csr_matrix((coef[used], (rows, local.reshape(-1))),
                            shape=(history.n_samples, len(uniq)))
        return mat, uniq

    def stresses_from(self, w: sp.csr_matrix, rows: np.ndarray, elements=None) -> np.ndarray:
        """Stress components (3, T, E') = W @ table[rows], for all or the given elements."""
        n_e = self.mesh.n_elements
        el = np.arange(n_e) if elements is None else np.asarray(elements, dtype=np.int64)
        if len(rows) == 0:
            return np.zeros((3, w.shape[0], len(el)))
        table = self.basis.table
        if elements is None:
            block = table[rows]
        else:
            block = table[np.ix_(rows, np.concatenate([el, n_e + el, 2 * n_e + el]))]
        h = np.asarray(w @ block)
        # Columns are [sxx | syy | sxy] per element: a view, no copy.
        return np.moveaxis(h.reshape(h.shape[0], 3, len(el)), 1, 0)

    def conditioned_load_matrix(self, history: LoadHistory, nodes=None, w=None):
        """``(C @ W, rows)``: the nodal loads on the conditioned grid (exact by linearity)."""
        wmat, rows = self.load_matrix(history, nodes, w)
        c, _ = self.conditioning(history)
        return (wmat if c is None else np.asarray((wmat.T @ c.T).T)), rows

    def stress_history(self, history: LoadHistory, elements=None,
                       conditioned: bool = True) -> np.ndarray:
        """
        Stress components (3, T', E') at the stress points, via the response basis.

        :param elements: element indices to evaluate (default: all).
        :param conditioned: on the conditioned grid (default), or one per raw sample.
        """
        if conditioned:
            return self.stresses_from(*self.conditioned_load_matrix(history), elements)
        return self.stresses_from(*self.load_matrix(history), elements)

    def measure_history(self, history: LoadHistory, elements=None) -> np.ndarray:
        """Return the series rainflow counts (T', E'), Pa: conditioned, configured measure."""
        return self.measure_of(self.stress_history(history, elements), elements)

    def measure_of(self, s: np.ndarray, elements=None) -> np.ndarray:
        """Return the configured measure (T, E') of stress components (3, T, E')."""
        ell = self.functionals if elements is None else self.functionals[elements]
        return measures.series(s, ell, self.config.measure)

    def damage_upper_bounds(self, history: LoadHistory, placed: Placement) -> np.ndarray:
        """
        Upper bounds on every element's damage without computing its stress history.

        Each measure is bounded by a norm, |measure| <= |sigma|_M (von Mises; the signed
        measures of :mod:`measure`). With Q[n, e] the largest norm at element e per newton
        at node n over all directions (:func:`~lifespan_fea.response.node_gain`), a
        contact with force F and nodal weights N_n adds at most |F| sum_n |N_n| max_n
        Q[n, e] (triangle inequality).

        - Maximum: over runs of samples that touch the same node sets, each set's largest
          |F| sum |N| times its largest gain.
        - Total variation: |vm(t+1) - vm(t)| <= |sigma(t+1) - sigma(t)|_M. When both samples
          have one contact on the same or adjacent outline edges, the change is split into
          the force change and the movement along the edge(s) (through their shared
          corner), the latter bounded by the edge gains of
          :meth:`~lifespan_fea.response.ResponseBasis.edge_gains`. Other steps use
          vm(t) + vm(t+1).
        - Conditioning: the low-pass kernel is non-negative with unit mass, so it raises
          neither the maximum nor the total variation of the zero-padded raw series; the
          padding adds at most the maximum at each end.
        - Range: max - min <= max for von Mises (>= 0), <= 2 max for a signed measure.
        """
        n_t, n_e = history.n_samples, self.mesh.n_elements
        nodes, w = placed.nodes, placed.weights
        if len(nodes) == 0:
            return np.zeros(n_e)
        live = w != 0.0
        keys, key_of = np.unique(np.sort(np.where(live, nodes, -1), axis=1), axis=0,
                                 return_inverse=True)
        key_of = key_of.reshape(-1)
        touched = np.unique(nodes[live])
        gain = self.basis.node_gain(touched)
        pos = np.searchsorted(touched, np.where(keys >= 0, keys, touched[0]))
        qmax = np.zeros((len(keys), n_e))
        for slot in range(keys.shape[1]):
            valid = keys[:, slot] >= 0
            if valid.any():
                qmax[valid] = np.maximum(qmax[valid], gain[pos[valid, slot]])
        fxy = history.force[:, :2]
        fmag = np.hypot(fxy[:, 0], fxy[:, 1])
        alpha = fmag * np.abs(w).sum(axis=1)

        # Maximum over runs of samples with the same contacted node sets.
        a = np.zeros((n_t, len(keys)))
        np.add.at(a, (history.sample, key_of), alpha)
        mask = a > 0
        starts = np.concatenate([[0], np.nonzero(np.any(mask[1:] != mask[:-1], axis=1))[0] + 1])
        hi = (sp.csr_matrix(np.maximum.reduceat(a, starts, axis=0)) @ qmax).max(axis=0)

        # Total variation.
        count = np.bincount(history.sample, minlength=n_t)
        first = np.full(n_t, -1)
        first[history.sample[::-1]] = np.arange(len(history.sample))[::-1]
        single = (count == 1) & (placed.edge[np.maximum(first, 0)] >= 0)
        c_t = np.maximum(first, 0)
        edge_t = np.where(single, placed.edge[c_t], -1)
        be = self.mesh.boundary_edges
        e0, e1 = edge_t[:-1], edge_t[1:]
        both = (e0 >= 0) & (e1 >= 0)
        ca, cb = be[np.maximum(e0, 0), :2], be[np.maximum(e1, 0), :2]
        shared = np.full(n_t - 1, -1)
        for i in (0, 1):
            for j in (0, 1):
                hit = both & (ca[:, i] == cb[:, j]) & (shared < 0)
                shared = np.where(hit, ca[:, i], shared)
        path = both & ((e0 == e1) | (shared >= 0))
        jump = ~path

        qcoef = np.zeros(len(keys))
        # Jump steps: vm(t) + vm(t+1), i.e. every contact of both samples at its maximum.
        jumps_at = np.zeros(n_t)
        jumps_at[:-1] += jump
        jumps_at[1:] += jump
        np.add.at(qcoef, key_of, alpha * jumps_at[history.sample])
        # Path steps.
        t0 = np.nonzero(path)[0]
        c0, c1 = c_t[t0], c_t[t0 + 1]
        s0, s1 = placed.s[c0], placed.s[c1]
        f0 = fmag[c0]
        df = np.hypot(*(fxy[c1] - fxy[c0]).T)
        np.add.at(qcoef, key_of[c1], np.abs(edge_shape(s1)).sum(axis=1) * df)
        gcoef = np.zeros((len(be), 2))
        same = e0[t0] == e1[t0]
        # Corner parameter of the shared node on each edge (0 at corner a, 1 at corner b).
        sh = shared[t0]
        corner0 = (be[e0[t0], 1] == sh).astype(float)
        corner1 = (be[e1[t0], 1] == sh).astype(float)
        # First leg on the earlier edge (to the new point, or to the shared corner) ...
        end0 = np.where(same, s1, corner0)
        np.add.at(gcoef, e0[t0],
                  np.abs(edge_shape(end0)[:, :2] - edge_shape(s0)[:, :2]) * f0[:, None])
        # ... and, for adjacent edges, the second leg from the corner on the later edge.
        adj = ~same
        leg = np.abs(edge_shape(s1[adj])[:, :2] - edge_shape(corner1[adj])[:, :2])
        np.add.at(gcoef, e1[t0][adj], leg * f0[adj, None])
        used = np.nonzero(gcoef.any(axis=1))[0]
        g = self.basis.edge_gains(used)
        tv = qcoef @ qmax + np.einsum('kc,kce->e', gcoef[used], g)
        signed = self.config.measure != 'von_mises'
        if not self.config.conditioning.raw:
            tv = tv + 2.0 * hi
        return bound_from_extent(hi, 2.0 * hi if signed else hi, tv, self.tool.material,
                                 self.config.damage)


def series_bounds(model: ToolModel, wmat, rows: np.ndarray, segment: int = 16,
                  elements=None) -> np.ndarray:
    """
    Upper bounds on every element's damage from the (conditioned) nodal loads ``wmat``.

    Interval arithmetic over time segments of ``segment`` samples, without computing any
    stress history. Over a segment each basis row's load lies in [mid - rad, mid + rad], so
    a linear stress quantity q = sum_r W[t, r] g[r] lies in mid @ g -/+ rad @ |g|. For an
    outline element the measure is linear (ell . sigma). For an interior one (the critical
    plane: a direction fixed over the history) it lies in [c - rho, c + rho], c the Mohr
    centre (linear) and rho the radius, bounded from the intervals of (sxx - syy) / 2 and
    sxy. The total variation is at most sum_r TV(W[:, r]) |g[r]| (|dc| + |d(sxx - syy)/2|
    + |dsxy| inside). These go into :func:`~lifespan_fea.damage.bound_from_extent`. Only
    for the signed measures (von Mises: +inf, no bound).

    :param elements: the elements to bound (default: all); the result has one per element.
    """
    n_all = model.mesh.n_elements
    el = np.arange(n_all) if elements is None else np.asarray(elements, dtype=np.int64)
    n_e = len(el)
    if model.config.measure == 'von_mises':
        return np.full(n_e, np.inf)
    w = np.asarray(wmat.toarray() if sp.issparse(wmat) else wmat, dtype=float)
    if w.shape[1] == 0:
        return np.zeros(n_e)
    table = model.basis.table
    if elements is None:
        comp = table[rows].reshape(len(rows), 3, n_e)                   # (r, 3, E')
    else:
        cols = np.concatenate([el, n_all + el, 2 * n_all + el])
        comp = table[np.ix_(rows, cols)].reshape(len(rows), 3, n_e)
    ell = model.functionals[el]
    inside = np.nonzero(np.isnan(ell[:, 0]))[0]
    ci = comp[:, :, inside]
    # One matrix of every linear quantity: [outline measure (E) | c | (sxx-syy)/2 | sxy].
    g = np.concatenate([np.einsum('rce,ec->re', comp, np.nan_to_num(ell)),
                        0.5 * (ci[:, 0] + ci[:, 1]), 0.5 * (ci[:, 0] - ci[:, 1]), ci[:, 2]],
                       axis=1)
    starts = np.arange(0, w.shape[0], segment)
    w_hi, w_lo = np.maximum.reduceat(w, starts, axis=0), np.minimum.reduceat(w, starts, axis=0)
    g_abs = np.abs(g)
    centre, spread = (0.5 * (w_hi + w_lo)) @ g, (0.5 * (w_hi - w_lo)) @ g_abs
    lo, hi = centre - spread, centre + spread
    var = np.abs(np.diff(w, axis=0)).sum(axis=0) @ g_abs                # (E + 3 n_in,)
    n_in = len(inside)
    top, bottom, tv = hi[:, :n_e].max(axis=0), lo[:, :n_e].min(axis=0), var[:n_e].copy()
    if n_in:
        c_lo, c_hi = lo[:, n_e:n_e + n_in], hi[:, n_e:n_e + n_in]
        rho = np.hypot(np.maximum(np.abs(lo[:, n_e + n_in:n_e + 2 * n_in]),
                                  np.abs(hi[:, n_e + n_in:n_e + 2 * n_in])),
                       np.maximum(np.abs(lo[:, n_e + 2 * n_in:]), np.abs(hi[:, n_e + 2 * n_in:])))
        top[inside] = (c_hi + rho).max(axis=0)
        bottom[inside] = (c_lo - rho).min(axis=0)
        tv[inside] = var[n_e:n_e + n_in] + var[n_e + n_in:n_e + 2 * n_in] + var[n_e + 2 * n_in:]
    # Slack for rounding: the exact series is summed in another order.
    scale = 1.0 + 1e-9
    big = np.maximum(np.abs(top), np.abs(bottom))
    return bound_from_extent(top + 1e-12 * big, (top - bottom) * scale + 1e-12 * big,
                             tv * scale + 1e-12 * big, model.tool.material, model.config.damage)


def direct_stress_history(model: ToolModel, history: LoadHistory,
                          conditioned: bool = True) -> np.ndarray:
    """
    Compute stresses (3, T', E) the reference way: each sample's load vector, solved.

    The conditioning (when asked for) is applied to the stresses, one solve per raw sample:
    independent of the fast path's conditioning of the nodal loads.
    """
    fea = model.basis.model
    f = np.zeros((fea.n_dof, history.n_samples))
    for t in range(history.n_samples):
        sel = history.sample == t
        if np.any(sel):
            f[:, t] = fea.load_vector(model.mapper, history.point[sel, :2],
                                      history.force[sel, :2])
    u = fea.solve(f)
    s = fea.stresses(u).transpose(0, 2, 1)                      # (3, T, E)
    c, _ = model.conditioning(history) if conditioned else (None, None)
    return s if c is None else np.einsum('jt,kte->kje', c, s)


def fast_max_damage(model: ToolModel, history: LoadHistory, first_batch: int = 8,
                    tighten_above: int = 400):
    """
    Exact (D_max, element, n_rainflow) while computing few elements' stress histories.

    Elements are ranked by :meth:`ToolModel.damage_upper_bounds`, and the top
    ``first_batch`` are evaluated exactly. If more than ``tighten_above`` elements still
    have a bound above the best damage, their bounds are tightened with
    :func:`series_bounds` (signed measures; its cost grows with those elements). Then every
    element whose bound still exceeds the best damage is evaluated.
    """
    material, cfg = model.tool.material, model.config.damage
    placed = model.mapper.place(history.point[:, :2])
    wmat, rows = model.conditioned_load_matrix(history, placed.nodes, placed.weights)
    bounds = model.damage_upper_bounds(history, placed)
    order = np.argsort(-bounds, kind='stable')
    order = order[bounds[order] > 0]
    best, best_e, n_rf = 0.0, -1, 0

    def evaluate(cand):
        nonlocal best, best_e, n_rf
        series = model.measure_of(model.stresses_from(wmat, rows, cand), cand)
        d, e, visited = max_damage(series, material, cfg, best)
        n_rf += visited
        if e >= 0:
            best, best_e = d, int(cand[e])

    if len(order):
        evaluate(order[:first_batch])
    rest = order[first_batch:]
    rest = rest[bounds[rest] > best]
    if len(rest) > tighten_above and model.config.measure != 'von_mises':
        tight = series_bounds(model, wmat, rows, elements=rest)
        order = np.argsort(-tight, kind='stable')
        rest = rest[order]
        bounds = bounds.copy()
        bounds[rest] = np.minimum(bounds[rest], tight[order])
        rest = rest[bounds[rest] > best]
        if len(rest) > first_batch:         # the most promising first: a higher best
            evaluate(rest[:first_batch])
            rest = rest[first_batch:]
            rest = rest[bounds[rest] > best]
    if len(rest):
        evaluate(rest)
    return best, best_e, n_rf


def estimate_rul(model: ToolModel, history: LoadHistory, full_map: bool = False) -> RulResult:
    """RUL of the tool under one episode's load history (exact; see :mod:`damage`)."""
    material = model.tool.material
    cfg = model.config.damage
    if full_map:
        dmg = all_damage(model.measure_history(history), material, cfg)
        weakest = int(np.argmax(dmg)) if np.any(dmg > 0) else -1
        d_max = float(dmg[weakest]) if weakest >= 0 else 0.0
        n_rf = int(np.sum(dmg > 0))
    else:
        dmg = None
        d_max, weakest, n_rf = fast_max_damage(model, history)
    rul = float(rul_from_damage(np.array([d_max]))[0]) if d_max > 0 else math.inf
    point = (tuple(float(v) for v in model.stress_points[weakest]) if weakest >= 0
             else (0.0, 0.0))
    return RulResult(rul, d_max, weakest, point, dmg, n_rf, history.planar_fraction_dropped())
