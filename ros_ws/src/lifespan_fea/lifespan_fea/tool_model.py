"""
A tool prepared for fast RUL estimates: mesh, load placement, response basis, conditioning.

:class:`ToolModel` holds everything that is computed once per tool and mesh (mesh, load
mapper, unit-load response basis, cached on disk, the conditioning matrices of recent
sample times) and turns one history into the fast path's input
(:meth:`ToolModel.episode_loads`: an :class:`~lifespan_fea.element_measure.EpisodeLoads`).
:func:`lifespan_fea.rul.estimate_rul` is the per-episode call.

Two FEA models (:attr:`FeaConfig.model`): ``plane_stress`` drops every load component
normal to the plate; ``plate`` adds Kirchhoff bending (:mod:`plate`) from the normal force
and the moment of a contact's offset from the mid-plane, and each element's damage is that
of its worse face (membrane + bending at z = +t/2, membrane - bending at z = -t/2). Both
faces are linear forms of the same response table (:meth:`ToolModel.face_loads`).
"""

from collections import OrderedDict
from dataclasses import dataclass, field
import pathlib
import threading
from typing import Optional

from lifespan_fea import measure as measures
from lifespan_fea.conditioning import conditioning_matrix, ConditioningConfig
from lifespan_fea.damage import all_damage, DamageConfig
from lifespan_fea.element_measure import ElementMeasure, EpisodeLoads
from lifespan_fea.fea import LoadMapper, LoadMapperConfig, PlaneStressModel
from lifespan_fea.mesh import Mesh, mesh_tool, MeshConfig
from lifespan_fea.modal import natural_frequencies
from lifespan_fea.plate import PlateModel
from lifespan_fea.response import cache_key, ResponseBasis
from lifespan_fea.search import faces
from lifespan_tools.history import LoadHistory
from lifespan_tools.tool import load_tool, Tool
import numpy as np
import scipy.sparse as sp


#: Conditioning matrices a tool model keeps (one per distinct set of sample times).
CONDITIONING_KEPT = 8
#: The FEA models (:attr:`FeaConfig.model`).
MODELS = ('plane_stress', 'plate')


@dataclass(frozen=True)
class FeaConfig:
    """
    Everything that decides an FEA result besides the tool and the loads.

    :param measure: the stress rainflow counts: ``'signed'`` (surface tangential stress,
        critical-plane normal stress inside; the default) or ``'von_mises'``.
    :param model: ``'plane_stress'`` (the loads normal to the plate dropped; the default)
        or ``'plate'`` (membrane and Kirchhoff bending, the worse face).
    """

    mesh: MeshConfig = field(default_factory=MeshConfig)
    loads: LoadMapperConfig = field(default_factory=LoadMapperConfig)
    damage: DamageConfig = field(default_factory=DamageConfig)
    conditioning: ConditioningConfig = field(default_factory=ConditioningConfig)
    measure: str = 'signed'
    model: str = 'plane_stress'

    def __post_init__(self):
        if self.measure not in measures.MEASURES:
            raise ValueError('measure must be one of %s, got %r'
                             % (measures.MEASURES, self.measure))
        if self.model not in MODELS:
            raise ValueError('model must be one of %s, got %r' % (MODELS, self.model))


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
        #: the Kirchhoff plate (``model: plate``), else None
        self.plate = (PlateModel(self.mesh, tool.material) if config.model == 'plate'
                      else None)
        self.basis = ResponseBasis(self.mesh, lambda: PlaneStressModel(self.mesh, tool.material),
                                   measures.metrics(self.mesh, config.measure), self.plate)
        #: the per-element measure (the basis's table, the functionals, the measure)
        self.element_measure = ElementMeasure(self.mesh, self.basis, self.functionals,
                                              config.measure)
        self._frequencies = None
        self._conditioning = OrderedDict()  # history times -> (C, grid), a few recent
        self._conditioning_lock = threading.Lock()
        self.cache_path = None
        if cache_dir is not None:
            key = cache_key(tool.content_hash, config.mesh.key(), config.measure,
                            config.model)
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
        preparation rather than at the first estimate. Both on one BLAS thread: OpenBLAS
        splits its sums by the thread count, so a basis computed on two threads differs
        from one computed on one by ~1e-12 relative, and every RUL after it in its last
        digits. On one thread the basis, and an episode log, do not depend on the caller's
        thread settings.
        """
        from threadpoolctl import threadpool_limits
        with threadpool_limits(limits=1):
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
        """
        Return ``(C, grid)`` of the configured conditioning, or (None, time) if raw.

        ``C`` depends on the sample times only, and an episode's times are the same from
        one episode to the next (seconds since its start, one per physics substep), so the
        last few are kept, keyed by the times themselves.
        """
        cfg = self.config.conditioning
        if cfg.raw:
            return None, history.time
        key = history.time.tobytes()
        with self._conditioning_lock:
            found = self._conditioning.get(key)
            if found is not None:
                self._conditioning.move_to_end(key)
                return found
        found = conditioning_matrix(history.time, self.cutoff_hz, cfg.resample_hz)
        with self._conditioning_lock:
            self._conditioning[key] = found
            if len(self._conditioning) > CONDITIONING_KEPT:
                self._conditioning.popitem(last=False)
        return found

    def forget_conditioning(self) -> None:
        """Drop the kept conditioning matrices (the next estimate builds its own)."""
        with self._conditioning_lock:
            self._conditioning.clear()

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

    def conditioned_load_matrix(self, history: LoadHistory, nodes=None, w=None):
        """``(C @ W, rows)``: the nodal loads on the conditioned grid (exact by linearity)."""
        wmat, rows = self.load_matrix(history, nodes, w)
        c, _ = self.conditioning(history)
        return (wmat if c is None else (c @ wmat).toarray()), rows

    def plate_load_matrix(self, history: LoadHistory):
        """
        Sparse (T, k) B and the k basis rows it uses: the bending loads of the history.

        A force (F_x, F_y, F_z) at (x, y, z) does the work F_z w - z (F_x w_x + F_y w_y) on
        the plate's deflection w (the fibre through the point turns with the slopes), so
        its generalised loads are those of the element basis at (x, y). Without a plate
        (``plane_stress``), or without contacts, B has no columns.
        """
        n_t = history.n_samples
        if self.plate is None or len(history.sample) == 0:
            return sp.csr_matrix((n_t, 0)), np.zeros(0, dtype=np.int64)
        pts = history.point[:, :2]
        element = self.plate.containing_elements(pts)
        value, grad_x, grad_y = self.plate.shape_functions(element, pts)
        f, z = history.force, history.point[:, 2:3]
        coef = value * f[:, 2:3] - z * (grad_x * f[:, 0:1] + grad_y * f[:, 1:2])
        dofs = self.basis.plate_offset + self.mesh.elements[element]
        used = coef != 0.0
        rows = np.repeat(history.sample, 6).reshape(-1, 6)[used]
        cols = self.basis.row_index(dofs[used])
        uniq, local = np.unique(cols, return_inverse=True)
        mat = sp.csr_matrix((coef[used], (rows, local.reshape(-1))), shape=(n_t, len(uniq)))
        return mat, uniq

    def conditioned_bending_matrix(self, history: LoadHistory):
        """``(C @ B, rows)``: the plate loads on the conditioned grid."""
        bend, rows = self.plate_load_matrix(history)
        c, _ = self.conditioning(history)
        return (bend if c is None else (c @ bend).toarray()), rows

    def face_loads(self, history: LoadHistory, nodes=None, w=None):
        """
        Return the conditioned loads ``[(W, rows)]`` of each face whose damage counts.

        Plane stress: one, the in-plane loads. Plate: the face z = +t/2 and the face
        z = -t/2 (:func:`~lifespan_fea.search.faces`).
        """
        membrane = self.conditioned_load_matrix(history, nodes, w)
        if self.plate is None:
            return [membrane]
        return faces(membrane, self.conditioned_bending_matrix(history))

    def stress_history(self, history: LoadHistory, elements=None,
                       conditioned: bool = True) -> np.ndarray:
        """
        Stress components (3, T', E') at the stress points, via the response basis.

        :param elements: element indices to evaluate (default: all).
        :param conditioned: on the conditioned grid (default), or one per raw sample.
        """
        loads = self.conditioned_load_matrix(history) if conditioned else self.load_matrix(history)
        return self.element_measure.stresses_from(*loads, elements)

    def measure_history(self, history: LoadHistory, elements=None) -> np.ndarray:
        """
        Return the series rainflow counts (T', E'), Pa: conditioned, configured measure.

        In the plate model, of the face z = +t/2 (:meth:`face_damage` takes both).
        """
        el = np.arange(self.mesh.n_elements) if elements is None else elements
        return self.element_measure.measure_from(*self.face_loads(history)[0], el)

    def face_damage(self, history: LoadHistory) -> np.ndarray:
        """Return every element's damage (E,): of its worse face, every element counted."""
        n = self.mesh.n_elements
        material, cfg = self.tool.material, self.config.damage
        membrane = self.conditioned_load_matrix(history)
        measure = self.element_measure
        if self.plate is None:
            return all_damage(measure.measure_from(*membrane, np.arange(n)), material, cfg)
        series = measure.face_series(membrane, self.conditioned_bending_matrix(history),
                                     np.arange(n))
        return all_damage(series, material, cfg).reshape(2, n).max(axis=0)

    def episode_loads(self, history: LoadHistory) -> EpisodeLoads:
        """Return the fast path's input of ``history``: placed, conditioned, measured."""
        placed = self.mapper.place(history.point[:, :2])
        membrane = self.conditioned_load_matrix(history, placed.nodes, placed.weights)
        bending = (None if self.plate is None
                   else self.conditioned_bending_matrix(history))
        return EpisodeLoads(history, placed, membrane, bending, self.element_measure,
                            self.tool.material, self.config.damage,
                            not self.config.conditioning.raw)
