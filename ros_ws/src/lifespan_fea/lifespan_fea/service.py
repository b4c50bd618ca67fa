"""
The ``estimate_rul`` / ``record_execution`` logic of fea_node, without ROS.

:class:`RulService` resolves the tool (built-in id or YAML path), keeps prepared tool
models (keyed by the tool file's content, so an edited file is re-read), validates the
history and answers with plain values. Every failure becomes ``success=False`` and a
reason; nothing raised here escapes to the node.
"""

from dataclasses import dataclass, field
import hashlib
import math
import os
import pathlib
import threading
from typing import Dict, List, Optional, Tuple

from lifespan_fea.conditioning import ConditioningConfig
from lifespan_fea.damage import DamageConfig, RUL_CAP
from lifespan_fea.fea import FeaError, LoadMapperConfig
from lifespan_fea.ledger import DamageLedger, LedgerError
from lifespan_fea.mesh import MeshConfig
from lifespan_fea.rul import estimate_rul, FeaConfig, ToolModel
from lifespan_tools.history import HistoryError, LoadHistory
from lifespan_tools.tool import (builtin_tool_ids, MATERIALS_FILE, parse_tool,
                                 resolve_tool_path, ToolFileError)


def default_cache_dir() -> pathlib.Path:
    """``$LIFESPAN_CACHE_DIR``, else ``$XDG_CACHE_HOME/lifespan_fea`` or ``~/.cache/...``."""
    env = os.environ.get('LIFESPAN_CACHE_DIR')
    if env:
        return pathlib.Path(env)
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return pathlib.Path(base) / 'lifespan_fea'


#: Valid ranges of the numeric parameters (also declared on the ROS parameters).
PARAMETER_RANGES: Dict[str, Tuple[float, float]] = {
    'mesh_size_m': (1e-4, 0.05), 'rul_cap': (1.0, 1e300), 'contact_tolerance_m': (0.0, 0.05),
    'endurance_limit_pa': (0.0, 1e12), 'max_cached_tools': (1, 1000),
    'cutoff_hz': (0.1, 1000.0), 'resample_hz': (1.0, 1e5), 'hysteresis_gate': (0.0, 0.2)}


@dataclass(frozen=True)
class FeaServiceConfig:
    """
    fea_node's parameters (declared as ROS parameters from this dataclass).

    :param tool: default tool when a request leaves ``tool`` empty: a built-in id (tool1 to
        tool4, tool1_notched, tool2_notched) or a tool YAML path.
    :param mesh_size_m: target element edge length, m.
    :param cache_dir: unit-response cache folder ('' = $LIFESPAN_CACHE_DIR, else
        ~/.cache/lifespan_fea: :func:`default_cache_dir`).
    :param rul_cap: finite value reported for an infinite RUL (no damage), executions.
    :param contact_tolerance_m: how far off the outline a contact point may lie, m.
    :param goodman: Goodman mean-stress correction (off, as in the paper).
    :param endurance_limit_pa: stress range below which cycles do no damage, Pa (0: none).
    :param ledger_path: damage ledger for ``record_execution`` ('' = service disabled).
    :param precompute_builtin: prepare every built-in tool at start-up, the default tool
        first (in a background thread; off: a tool is prepared at its first request).
    :param max_cached_tools: prepared tool models kept in memory.
    :param materials_file: the materials file that tool files name their material from
        ('' = the shipped one, :data:`~lifespan_tools.tool.MATERIALS_FILE`).
    :param conditioning: ``'lowpass'`` (Gaussian low-pass, fixed grid, zero ends) or
        ``'raw'`` (every sample as it is, for comparison); see
        :mod:`lifespan_fea.conditioning`.
    :param cutoff_hz: -3 dB frequency of the low-pass, Hz; at most f1 / 4 of the tool is
        used.
    :param resample_hz: rate of the conditioned grid, Hz (>= 8 x cutoff_hz).
    :param stress_measure: ``'signed'`` (surface tangential stress, critical-plane normal
        stress inside) or ``'von_mises'``.
    :param hysteresis_gate: rainflow ignores excursions below this fraction of an
        element's stress range (a guard, not a filter).
    :param model: ``'plane_stress'`` (the paper's 2-D FEA: load components normal to the
        plate dropped) or ``'plate'`` (membrane and Kirchhoff bending, worse face). The
        default stays plane stress: on Object-Moving the normal share is the solver's
        friction (docs/fea/bending.md), which the plate model would count as damage.
    """

    tool: str = 'tool1'
    mesh_size_m: float = 0.0035
    cache_dir: str = ''
    rul_cap: float = RUL_CAP
    contact_tolerance_m: float = 0.002
    goodman: bool = False
    endurance_limit_pa: float = 0.0
    ledger_path: str = ''
    precompute_builtin: bool = True
    max_cached_tools: int = 16
    materials_file: str = ''
    conditioning: str = 'lowpass'
    cutoff_hz: float = ConditioningConfig.cutoff_hz
    resample_hz: float = ConditioningConfig.resample_hz
    stress_measure: str = 'signed'
    hysteresis_gate: float = DamageConfig.hysteresis_gate
    model: str = 'plane_stress'

    def __post_init__(self):
        for name, (lo, hi) in PARAMETER_RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or not lo <= value <= hi:
                raise ValueError('%s must lie in [%g, %g], got %r' % (name, lo, hi, value))
        if not isinstance(self.tool, str) or not self.tool:
            raise ValueError('tool must be a built-in id or a tool YAML path')
        if not isinstance(self.materials_file, str):
            raise ValueError('materials_file must be a path or empty')
        self.fea_config()           # the conditioning, measure and model checks

    def materials_path(self) -> pathlib.Path:
        """Return the materials file in use."""
        return pathlib.Path(self.materials_file) if self.materials_file else MATERIALS_FILE

    def fea_config(self) -> FeaConfig:
        """Return the FEA options these parameters stand for."""
        return FeaConfig(
            mesh=MeshConfig.of_size(self.mesh_size_m),
            loads=LoadMapperConfig(tolerance_m=float(self.contact_tolerance_m)),
            damage=DamageConfig(goodman=self.goodman,
                                endurance_limit_pa=float(self.endurance_limit_pa),
                                hysteresis_gate=float(self.hysteresis_gate)),
            conditioning=ConditioningConfig(self.conditioning, float(self.cutoff_hz),
                                            float(self.resample_hz)),
            measure=self.stress_measure, model=self.model)

    def cache_path(self) -> pathlib.Path:
        """Return the cache folder in use."""
        return pathlib.Path(self.cache_dir) if self.cache_dir else default_cache_dir()


@dataclass
class RulReply:
    """Plain-value reply of ``estimate_rul`` (all floats finite)."""

    success: bool
    message: str = ''
    rul: float = 0.0
    max_damage: float = 0.0
    weakest_point: Tuple[float, float] = (0.0, 0.0)
    element_damage: List[float] = field(default_factory=list)
    model: Optional[ToolModel] = None


@dataclass
class RecordReply:
    """Plain-value reply of ``record_execution`` (all floats finite)."""

    success: bool
    message: str = ''
    executions: int = 0
    episode_rul: float = 0.0
    accumulated_damage: float = 0.0
    executions_left: float = 0.0
    broken: bool = False
    weakest_point: Tuple[float, float] = (0.0, 0.0)
    repeat: bool = False


_EXPECTED = (ToolFileError, HistoryError, FeaError, LedgerError, ValueError, OSError)


class RulService:
    """
    Prepared tool models and the two requests of fea_node.

    :param config: validated parameters.
    """

    def __init__(self, config: FeaServiceConfig = FeaServiceConfig()):
        self.config = config
        self.fea_config = config.fea_config()
        self._models: Dict[str, ToolModel] = {}
        self._lock = threading.Lock()
        self._ledger: Optional[DamageLedger] = None

    def cap(self, value: float) -> float:
        """Finite value for messages: +inf and anything above the cap become the cap."""
        return float(min(value, self.config.rul_cap)) if not math.isnan(value) else 0.0

    def model_for(self, tool: str) -> ToolModel:
        """
        Return the prepared model of a tool id or path.

        The file is read on every call, so an edited file is picked up, but it is parsed
        and validated only when its text (or the materials file) is new: parsing a
        built-in tool costs about 30 ms, several times an RUL estimate.
        """
        path = resolve_tool_path(tool or self.config.tool)
        try:
            data = path.read_bytes()
            data.decode()
        except (OSError, UnicodeDecodeError) as exc:
            raise ToolFileError('%s: cannot read: %s' % (path, exc)) from exc
        materials = self.config.materials_path()
        try:
            materials_data = materials.read_bytes()
        except OSError:
            # Only a tool that names its material needs the file; parse_tool says so.
            materials_data = b'\0unreadable'
        key = hashlib.sha256(data + materials_data).hexdigest()
        with self._lock:
            model = self._models.get(key)
            if model is None:
                parsed = parse_tool(data.decode(), str(path), materials)
                model = ToolModel(parsed, self.fea_config, self.config.cache_path())
                if len(self._models) >= self.config.max_cached_tools:
                    self._models.pop(next(iter(self._models)))
                self._models[key] = model
            return model

    def precompute_builtin(self, stop: Optional[threading.Event] = None) -> List[str]:
        """
        Prepare every built-in tool (from the disk cache when it is there).

        The default tool goes first when it is a built-in one: requests name it most, and
        a request for a tool waits while another is being prepared.
        """
        done = []
        for tool_id in sorted(builtin_tool_ids(), key=lambda t: t != self.config.tool):
            if stop is not None and stop.is_set():
                break
            self.model_for(tool_id)
            done.append(tool_id)
        return done

    def estimate(self, tool: str, history: LoadHistory, full_map: bool = True) -> RulReply:
        """Answer ``estimate_rul``."""
        try:
            model = self.model_for(tool)
            result = estimate_rul(model, history, full_map=full_map)
        except _EXPECTED as exc:
            return RulReply(False, str(exc))
        damage = [] if result.element_damage is None else [
            float(d) for d in result.element_damage]
        note = ''
        if result.out_of_plane_fraction > 0.01:
            note = ('%.1f%% of the force magnitude is normal to the plate and %s'
                    % (100 * result.out_of_plane_fraction,
                       'bends it (plate model)' if model.plate is not None
                       else 'was ignored (plane stress)'))
        return RulReply(True, note, self.cap(result.rul), float(result.max_damage),
                        (float(result.weakest_point[0]), float(result.weakest_point[1])),
                        damage, model)

    def record(self, tool: str, history: LoadHistory, execution_id: int = 0) -> RecordReply:
        """
        Answer ``record_execution`` (adds to the ledger at ``ledger_path``).

        An ``execution_id`` > 0 already in the ledger is not added again.
        """
        if not self.config.ledger_path:
            return RecordReply(False, 'no ledger: set the ledger_path parameter')
        try:
            model = self.model_for(tool)
            with self._lock:
                if self._ledger is None or self._ledger.model is not model:
                    self._ledger = DamageLedger(pathlib.Path(self.config.ledger_path), model)
                repeat = self._ledger.recorded(int(execution_id))
                state = self._ledger.record(history, execution_id=int(execution_id))
        except _EXPECTED as exc:
            return RecordReply(False, str(exc))
        return RecordReply(True, 'execution %d is already in the ledger: not added again'
                           % execution_id if repeat else '', int(state.executions),
                           self.cap(state.episode_rul),
                           float(state.accumulated_damage), self.cap(state.executions_left),
                           bool(state.broken),
                           (float(state.weakest_point[0]), float(state.weakest_point[1])),
                           repeat)
