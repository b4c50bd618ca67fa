"""
Upper bounds on every element's damage, without computing its stress history.

Two bounds, each safe (never below the exact damage) and each fed to
:func:`~lifespan_fea.damage.bound_from_extent`, which turns bounds on a series' maximum,
range and total variation into a bound on its Miner damage:

- :func:`load_bounds` works from the raw contacts alone. Each measure is bounded by a norm,
  |measure| <= |sigma|_M (von Mises; the signed measures of :mod:`measure`). With
  Q[n, e] the largest norm at element e per newton at node n over all directions
  (:meth:`~lifespan_fea.response.ResponseBasis.node_gain`), a contact with force F and
  nodal weights N_n adds at most |F| sum_n |N_n| max_n Q[n, e] (triangle inequality).

  - Maximum: over runs of samples that touch the same node sets, each set's largest
    |F| sum |N| times its largest gain.
  - Total variation: |m(t+1) - m(t)| <= |sigma(t+1) - sigma(t)|_M. When both samples have
    one contact on the same or adjacent outline edges (a *path* step), the change is split
    into the force change and the movement along the edge(s) (through their shared
    corner), the latter bounded by the edge gains of
    :meth:`~lifespan_fea.response.ResponseBasis.edge_gains`. Other (*jump*) steps use
    m(t) + m(t+1).
  - Conditioning: the low-pass kernel is non-negative with unit mass, so it raises neither
    the maximum nor the total variation of the zero-padded raw series; the padding adds
    at most the maximum at each end.
  - Range: max - min <= max for von Mises (>= 0), <= 2 max for a signed measure.

- :func:`interval_bounds` works from the conditioned nodal loads, by interval arithmetic
  over time segments: tighter, at a cost that grows with the elements bounded.

Both take the history as an :class:`~lifespan_fea.element_measure.EpisodeLoads` (its
contacts, placement, conditioned loads and measure), not the tool model.
"""

from typing import NamedTuple

from lifespan_fea.banded import banded_product, in_blocks
from lifespan_fea.damage import bound_from_extent
from lifespan_fea.element_measure import ElementMeasure, EpisodeLoads
from lifespan_fea.fea import edge_shape, Placement
from lifespan_tools.history import LoadHistory
import numpy as np
import scipy.sparse as sp


#: Segments per block of the interval bound's block product.
SEGMENT_BLOCK = 16


class NodeSets(NamedTuple):
    """The distinct sets of nodes the contacts load, and what each can do to each element."""

    #: (K, 6) sorted node ids of each set (-1: unused slot).
    keys: np.ndarray
    #: (L,) the set of each contact.
    of_contact: np.ndarray
    #: (K, E) the largest norm gain of any node of the set at each element, per newton.
    gain: np.ndarray


def unique_rows(a: np.ndarray):
    """``np.unique(a, axis=0, return_inverse=True)`` of an integer (n, k) array, faster."""
    order = np.lexsort(a.T[::-1])
    ordered = a[order]
    new = np.concatenate([[True], np.any(ordered[1:] != ordered[:-1], axis=1)])
    inverse = np.empty(len(a), dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    return ordered[new], inverse


def node_sets(measure: ElementMeasure, placed: Placement) -> NodeSets:
    """Group the contacts by the node set they load; each set's gain at every element."""
    live = placed.weights != 0.0
    keys, of_contact = unique_rows(np.sort(np.where(live, placed.nodes, -1), axis=1))
    touched = np.unique(placed.nodes[live])
    node_gain = measure.basis.node_gain(touched)
    pos = np.searchsorted(touched, np.where(keys >= 0, keys, touched[0]))
    gain = np.zeros((len(keys), measure.n_elements))
    for slot in range(keys.shape[1]):
        valid = keys[:, slot] >= 0
        if valid.any():
            gain[valid] = np.maximum(gain[valid], node_gain[pos[valid, slot]])
    return NodeSets(keys, of_contact, gain)


def peak_bound(history: LoadHistory, sets: NodeSets, strength: np.ndarray) -> np.ndarray:
    """
    Bound (E,) on each element's largest |measure|.

    :param strength: (L,) |F| sum |N| of each contact.
    """
    load = np.zeros((history.n_samples, len(sets.keys)))
    np.add.at(load, (history.sample, sets.of_contact), strength)
    # Runs of samples that load the same sets: each run's largest load per set.
    on = load > 0
    starts = np.concatenate([[0], np.nonzero(np.any(on[1:] != on[:-1], axis=1))[0] + 1])
    return (sp.csr_matrix(np.maximum.reduceat(load, starts, axis=0)) @ sets.gain).max(axis=0)


class Steps(NamedTuple):
    """Consecutive sample pairs (t, t + 1) that are path steps, and where their contacts lie."""

    #: (P,) the first sample of each path step.
    at: np.ndarray
    #: (P,) the contact of sample t and of sample t + 1.
    before: np.ndarray
    after: np.ndarray
    #: (P,) their outline edges, and the node the two edges share (-1: the same edge).
    edge_before: np.ndarray
    edge_after: np.ndarray
    shared: np.ndarray
    #: (T - 1,) True where a step is a jump (not a path step).
    jump: np.ndarray


def classify_steps(history: LoadHistory, placed: Placement, boundary_edges: np.ndarray) -> Steps:
    """Find the path steps: one contact in both samples, on the same or adjacent edges."""
    n_t = history.n_samples
    count = np.bincount(history.sample, minlength=n_t)
    first = np.full(n_t, -1)
    first[history.sample[::-1]] = np.arange(len(history.sample))[::-1]
    contact = np.maximum(first, 0)
    single = (count == 1) & (placed.edge[contact] >= 0)
    edge = np.where(single, placed.edge[contact], -1)
    e0, e1 = edge[:-1], edge[1:]
    both = (e0 >= 0) & (e1 >= 0)
    ends0, ends1 = boundary_edges[np.maximum(e0, 0), :2], boundary_edges[np.maximum(e1, 0), :2]
    shared = np.full(n_t - 1, -1)
    for i in (0, 1):
        for j in (0, 1):
            hit = both & (ends0[:, i] == ends1[:, j]) & (shared < 0)
            shared = np.where(hit, ends0[:, i], shared)
    path = both & ((e0 == e1) | (shared >= 0))
    at = np.nonzero(path)[0]
    return Steps(at, contact[at], contact[at + 1], e0[at], e1[at], shared[at], ~path)


def path_coefficients(steps: Steps, placed: Placement, force: np.ndarray,
                      boundary_edges: np.ndarray, n_sets: int, of_contact: np.ndarray):
    """
    Coefficients of the path steps' variation bound.

    Returns ``(per_set (K,), per_edge (B, 2))``: the force changes, weighted by the nodal
    weights of the later point, per node set; and the movement of the point along each
    edge (|N(s_after) - N(s_before)| at the two corners, by the earlier force), per edge.
    """
    s0, s1 = placed.s[steps.before], placed.s[steps.after]
    f0 = np.hypot(force[steps.before, 0], force[steps.before, 1])
    df = np.hypot(*(force[steps.after] - force[steps.before]).T)
    per_set = np.zeros(n_sets)
    np.add.at(per_set, of_contact[steps.after], np.abs(edge_shape(s1)).sum(axis=1) * df)
    per_edge = np.zeros((len(boundary_edges), 2))
    same = steps.edge_before == steps.edge_after
    # Corner parameter of the shared node on each edge (0 at corner a, 1 at corner b).
    corner0 = (boundary_edges[steps.edge_before, 1] == steps.shared).astype(float)
    corner1 = (boundary_edges[steps.edge_after, 1] == steps.shared).astype(float)
    # First leg on the earlier edge (to the new point, or to the shared corner) ...
    end0 = np.where(same, s1, corner0)
    np.add.at(per_edge, steps.edge_before,
              np.abs(edge_shape(end0)[:, :2] - edge_shape(s0)[:, :2]) * f0[:, None])
    # ... and, for adjacent edges, the second leg from the corner on the later edge.
    adj = ~same
    leg = np.abs(edge_shape(s1[adj])[:, :2] - edge_shape(corner1[adj])[:, :2])
    np.add.at(per_edge, steps.edge_after[adj], leg * f0[adj, None])
    return per_set, per_edge


def variation_bound(measure: ElementMeasure, history: LoadHistory, placed: Placement,
                    sets: NodeSets, strength: np.ndarray) -> np.ndarray:
    """Bound (E,) on each element's total variation of the raw (unconditioned) series."""
    n_t = history.n_samples
    be = measure.mesh.boundary_edges
    steps = classify_steps(history, placed, be)
    # Jump steps: m(t) + m(t+1), i.e. every contact of both samples at its maximum.
    jumps_at = np.zeros(n_t)
    jumps_at[:-1] += steps.jump
    jumps_at[1:] += steps.jump
    per_set = np.zeros(len(sets.keys))
    np.add.at(per_set, sets.of_contact, strength * jumps_at[history.sample])
    path_set, per_edge = path_coefficients(steps, placed, history.force[:, :2], be,
                                           len(sets.keys), sets.of_contact)
    per_set += path_set
    used = np.nonzero(per_edge.any(axis=1))[0]
    edge_gain = measure.basis.edge_gains(used)
    return per_set @ sets.gain + np.einsum('kc,kce->e', per_edge[used], edge_gain)


def load_extents(loads: EpisodeLoads):
    """
    Bounds (E,) on each element's largest |measure| and total variation, from the contacts.

    Of the conditioned series (the conditioning adds at most 2 max to the variation).
    """
    history, placed, measure = loads.history, loads.placed, loads.measure
    n_e = measure.n_elements
    if len(placed.nodes) == 0:
        return np.zeros(n_e), np.zeros(n_e)
    sets = node_sets(measure, placed)
    fxy = history.force[:, :2]
    strength = np.hypot(fxy[:, 0], fxy[:, 1]) * np.abs(placed.weights).sum(axis=1)
    hi = peak_bound(history, sets, strength)
    tv = variation_bound(measure, history, placed, sets, strength)
    if loads.conditioned:
        tv = tv + 2.0 * hi
    return hi, tv


def bending_extents(measure: ElementMeasure, bend, rows: np.ndarray):
    """
    Bounds (E,) on the largest |measure| and the total variation of the bending stress.

    ``bend`` (T', k) are the (conditioned) plate loads on basis ``rows``; each row's stress
    at an element has the norm ``row_gains`` at most per unit load (the metrics of
    :mod:`measure`, which bound every measure), so the triangle inequality over the rows
    gives both. The stress of a face is membrane plus or minus bending, so each of its
    bounds is at most the sum of the two.
    """
    n_e = measure.n_elements
    if bend.shape[1] == 0:
        return np.zeros(n_e), np.zeros(n_e)
    b = np.asarray(bend.toarray() if sp.issparse(bend) else bend, dtype=float)
    gain = measure.basis.row_gains(rows)                                   # (k, E)
    hi = np.abs(b).max(axis=0) @ gain
    tv = np.abs(np.diff(b, axis=0)).sum(axis=0) @ gain
    return hi, tv


def extent_bounds(loads: EpisodeLoads, hi: np.ndarray, tv: np.ndarray) -> np.ndarray:
    """Turn the extents into damage bounds (E,) (range: 2 max signed, max von Mises)."""
    return bound_from_extent(hi, 2.0 * hi if loads.measure.signed else hi, tv,
                             loads.material, loads.damage)


def load_bounds(loads: EpisodeLoads) -> np.ndarray:
    """Upper bounds (E,) on every element's damage from the contacts (see module doc)."""
    return extent_bounds(loads, *load_extents(loads))


def linear_quantities(measure: ElementMeasure, rows: np.ndarray, elements: np.ndarray):
    """
    Per basis row, every stress quantity the interval bound needs, linear in the loads.

    :param elements: element indices, in order (all of them: ``arange(E)``).
    :returns: ``(g (r, E' + 3 n_in), inside)``: the columns are the outline measure of each
    element (ell . sigma; NaN functionals inside give 0), then, for the ``inside`` elements,
    the Mohr centre, (sxx - syy) / 2 and sxy.
    """
    n_all, n_e = measure.n_elements, len(elements)
    if n_e == n_all:                                        # all of them, in order
        comp = measure.basis.table[rows].reshape(len(rows), 3, n_e)           # (r, 3, E)
    else:
        cols = np.concatenate([elements, n_all + elements, 2 * n_all + elements])
        comp = measure.basis.table[np.ix_(rows, cols)].reshape(len(rows), 3, n_e)
    ell = measure.functionals[elements]
    inside = np.nonzero(np.isnan(ell[:, 0]))[0]
    ci = comp[:, :, inside]
    g = np.concatenate([np.einsum('rce,ec->re', comp, np.nan_to_num(ell)),
                        0.5 * (ci[:, 0] + ci[:, 1]), 0.5 * (ci[:, 0] - ci[:, 1]), ci[:, 2]],
                       axis=1)
    return g, inside


def interval_bounds(loads: EpisodeLoads, segment: int = 16, elements=None) -> np.ndarray:
    """
    Upper bounds on every element's damage from the (conditioned) nodal loads.

    Interval arithmetic over time segments of ``segment`` samples, without computing any
    stress history. Over a segment each basis row's load lies in [mid - rad, mid + rad], so
    a linear stress quantity q = sum_r W[t, r] g[r] lies in mid @ g -/+ rad @ |g|. For an
    outline element the measure is linear (ell . sigma). For an interior one (the critical
    plane: a direction fixed over the history) it lies in [c - rho, c + rho], c the Mohr
    centre (linear) and rho the radius, bounded from the intervals of (sxx - syy) / 2 and
    sxy. The total variation is at most sum_r TV(W[:, r]) |g[r]| (|dc| + |d(sxx - syy)/2|
    + |dsxy| inside). Only for the signed measures (von Mises: +inf, no bound).

    The loads are the membrane ones (``loads.membrane``); with ``loads.bending`` (the
    plate) the bound is of the worse face, membrane plus or minus bending (the intervals
    of the two add, per face).

    :param elements: the elements to bound (default: all); the result has one per element.
    """
    measure = loads.measure
    el = (np.arange(measure.n_elements) if elements is None
          else np.asarray(elements, dtype=np.int64))
    n_e = len(el)
    if not measure.signed:
        return np.full(n_e, np.inf)
    parts = [loads.membrane] + ([loads.bending] if loads.bending is not None else [])
    intervals = [_intervals(measure, w, r, el, segment) for w, r in parts]
    intervals = [x for x in intervals if x is not None]
    if not intervals:
        return np.zeros(n_e)
    inside = np.nonzero(np.isnan(measure.functionals[el, 0]))[0]
    (centre, spread, var), more = intervals[0], intervals[1:]
    if not more:
        return _bound_of_intervals(loads, centre - spread, centre + spread, var, n_e, inside)
    b_centre, b_spread, b_var = more[0]
    faces = [_bound_of_intervals(loads, centre + sign * b_centre - (spread + b_spread),
                                 centre + sign * b_centre + (spread + b_spread), var + b_var,
                                 n_e, inside) for sign in (1.0, -1.0)]
    return np.maximum(*faces)


def _intervals(measure: ElementMeasure, wmat, rows: np.ndarray, el: np.ndarray,
               segment: int):
    """Per segment, the centre and spread of each linear quantity, and its variation."""
    w = np.asarray(wmat.toarray() if sp.issparse(wmat) else wmat, dtype=float)
    if w.shape[1] == 0:
        return None
    g, _ = linear_quantities(measure, rows, el)
    blocks = in_blocks(w, segment)
    w_hi, w_lo = blocks.max(axis=1), blocks.min(axis=1)
    g_abs = np.abs(g)
    # Segments where a row carries no load are zero: blocks of 16 segments skip them.
    centre = banded_product(0.5 * (w_hi + w_lo), g, SEGMENT_BLOCK)
    spread = banded_product(0.5 * (w_hi - w_lo), g_abs, SEGMENT_BLOCK)
    var = np.abs(np.diff(w, axis=0)).sum(axis=0) @ g_abs                # (E' + 3 n_in,)
    return centre, spread, var


def _bound_of_intervals(loads: EpisodeLoads, lo, hi, var, n_e: int,
                        inside: np.ndarray) -> np.ndarray:
    """Damage bounds from the intervals of the measure (outline) and Mohr quantities."""
    n_in = len(inside)
    top, bottom, tv = hi[:, :n_e].max(axis=0), lo[:, :n_e].min(axis=0), var[:n_e].copy()
    if n_in:
        c_lo, c_hi = lo[:, n_e:n_e + n_in], hi[:, n_e:n_e + n_in]
        half = slice(n_e + n_in, n_e + 2 * n_in)
        shear = slice(n_e + 2 * n_in, None)
        rho = np.hypot(np.maximum(np.abs(lo[:, half]), np.abs(hi[:, half])),
                       np.maximum(np.abs(lo[:, shear]), np.abs(hi[:, shear])))
        top[inside] = (c_hi + rho).max(axis=0)
        bottom[inside] = (c_lo - rho).min(axis=0)
        tv[inside] = var[n_e:n_e + n_in] + var[half] + var[shear]
    # Slack for rounding: the exact series is summed in another order.
    scale = 1.0 + 1e-9
    big = np.maximum(np.abs(top), np.abs(bottom))
    return bound_from_extent(top + 1e-12 * big, (top - bottom) * scale + 1e-12 * big,
                             tv * scale + 1e-12 * big, loads.material, loads.damage)
