"""
Tool library: tool geometry and material, loaded and validated from YAML files.

A tool is a plate in the x-y plane of the tool frame (origin at the centre of the mount, z
normal to the plate), made of convex polygon regions, each extruded by its thickness, minus
optional cutouts; the material inside the mount polygon is clamped. The same file drives
the FEA mesh and the simulator's collision body, so the geometry has one source of truth.
"""

from dataclasses import dataclass, field
import hashlib
import math
import pathlib
from typing import Any, Dict, List, Sequence, Tuple, Union

from lifespan_tools.yaml_io import load_yaml, yaml_problem
import shapely
from shapely.geometry import Polygon
from shapely.ops import unary_union

DATA_DIR = pathlib.Path(__file__).resolve().parent / 'data'
TOOLS_DIR = DATA_DIR / 'tools'
MATERIALS_FILE = DATA_DIR / 'materials.yaml'

Point2 = Tuple[float, float]


class ToolFileError(ValueError):
    """A tool or material definition that cannot be used, with the file and the problem."""


@dataclass(frozen=True)
class Material:
    """
    Linear-elastic material with a Basquin S-N curve.

    Basquin: ``N = basquin_a * delta_sigma ** (-basquin_b)``, ``delta_sigma`` the stress
    range in Pa.
    """

    name: str
    youngs_modulus_pa: float
    poissons_ratio: float
    density_kg_m3: float
    basquin_a: float
    basquin_b: float
    ultimate_strength_pa: float = math.inf
    endurance_limit_pa: float = 0.0

    def __post_init__(self):
        numbers = {k: getattr(self, k) for k in (
            'youngs_modulus_pa', 'poissons_ratio', 'density_kg_m3', 'basquin_a',
            'basquin_b', 'ultimate_strength_pa', 'endurance_limit_pa')}
        for key, value in numbers.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError('%s must be a number, got %r (%s)'
                                 % (key, value, type(value).__name__))
            if math.isnan(value):
                raise ValueError('%s is NaN' % key)
        if not (0 < self.youngs_modulus_pa < math.inf):
            raise ValueError('youngs_modulus_pa must be > 0 and finite')
        if not (-1.0 < self.poissons_ratio < 0.5):
            raise ValueError('poissons_ratio must lie in (-1, 0.5), got %r'
                             % self.poissons_ratio)
        if not (0 < self.density_kg_m3 < math.inf):
            raise ValueError('density_kg_m3 must be > 0 and finite')
        if not (0 < self.basquin_a < math.inf) or not (0 < self.basquin_b < math.inf):
            raise ValueError('basquin_a and basquin_b must be > 0 and finite')
        if self.basquin_b < 1.0:
            raise ValueError('basquin_b must be >= 1 (S-N exponents of real materials are)')
        if not self.ultimate_strength_pa > 0 or self.endurance_limit_pa < 0:
            raise ValueError('ultimate_strength_pa must be > 0 and endurance_limit_pa >= 0')


@dataclass(frozen=True)
class Region:
    """A convex polygon of the plate (tool frame, m) with its thickness (m)."""

    polygon: Tuple[Point2, ...]
    thickness_m: float


@dataclass(frozen=True)
class Tool:
    """A validated tool: regions, cutouts, mount, material, and its source text's hash."""

    name: str
    material: Material
    regions: Tuple[Region, ...]
    cutouts: Tuple[Tuple[Point2, ...], ...]
    mount: Tuple[Point2, ...]
    source: str = ''
    content_hash: str = ''
    solid: Any = field(default=None, compare=False, repr=False)

    @property
    def mount_polygon(self) -> Polygon:
        """Return the clamped polygon as a shapely geometry."""
        return Polygon(self.mount)


def builtin_tool_ids() -> List[str]:
    """Ids of the tools shipped with the package (file stems in ``data/tools``)."""
    return sorted(p.stem for p in TOOLS_DIR.glob('*.yaml'))


def load_materials(path: pathlib.Path = MATERIALS_FILE) -> Dict[str, Material]:
    """Load a materials file (name -> Material); the shipped one by default."""
    return _materials(_read_text(pathlib.Path(path)), str(path))


def _materials(text: str, source: str) -> Dict[str, Material]:
    data = _parse(text, source)
    if not isinstance(data, dict):
        raise ToolFileError('%s: expected a mapping of material names' % source)
    return {name: _material(name, spec, source) for name, spec in data.items()}


def resolve_tool_path(tool: str) -> pathlib.Path:
    """Map a built-in id (``tool1``) or a path to a tool YAML file to that file's path."""
    if not isinstance(tool, str) or not tool.strip():
        raise ToolFileError('tool must be a built-in id %s or a path to a tool YAML file'
                            % builtin_tool_ids())
    candidate = TOOLS_DIR / (tool + '.yaml')
    if '/' not in tool and candidate.is_file():
        return candidate
    path = pathlib.Path(tool).expanduser()
    if path.suffix in ('.yaml', '.yml') or '/' in tool:
        if not path.is_file():
            raise ToolFileError('%s: no such tool file' % tool)
        return path
    raise ToolFileError('unknown tool %r: built-in ids are %s, or give a path to a YAML file'
                        % (tool, builtin_tool_ids()))


def load_tool(tool: Union[str, pathlib.Path],
              materials_file: pathlib.Path = MATERIALS_FILE) -> Tool:
    """Load and validate a tool from a built-in id or a YAML path."""
    path = resolve_tool_path(str(tool))
    return parse_tool(_read_text(path), str(path), materials_file)


def _read_text(path: pathlib.Path) -> str:
    try:
        return path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ToolFileError('%s: cannot read: %s' % (path, exc)) from exc


def parse_tool(text: str, source: str = '<string>',
               materials_file: pathlib.Path = MATERIALS_FILE) -> Tool:
    """
    Validate tool YAML text; errors name ``source`` and the problem.

    :param materials_file: where a material given by name is looked up.
    """
    data = _parse(text, source)
    if not isinstance(data, dict):
        raise ToolFileError('%s: a tool file must be a mapping' % source)
    for key in ('name', 'thickness', 'material', 'regions', 'mount'):
        if key not in data:
            raise ToolFileError('%s: missing required key %r' % (source, key))
    name = data['name']
    if not isinstance(name, str) or not name:
        raise ToolFileError('%s: name must be a non-empty string' % source)
    default_t = _number(data['thickness'], 'thickness', source)
    if default_t <= 0:
        raise ToolFileError('%s: thickness must be > 0, got %r' % (source, default_t))
    digest = hashlib.sha256(text.encode())
    if 'materials_file' in data:
        materials_file = _materials_path(data['materials_file'], source)
    material = _tool_material(data['material'], name, materials_file, digest, source)
    regions = _regions(data['regions'], default_t, source)
    cutouts = []
    for i, spec in enumerate(data.get('cutouts') or []):
        if not isinstance(spec, dict) or 'polygon' not in spec:
            raise ToolFileError('%s: cutouts[%d] needs a polygon' % (source, i))
        cutouts.append(tuple(_polygon(spec['polygon'], 'cutouts[%d]' % i, source)))
    mount_spec = data['mount']
    if not isinstance(mount_spec, dict) or 'polygon' not in mount_spec:
        raise ToolFileError('%s: mount needs a polygon' % source)
    mount = tuple(_polygon(mount_spec['polygon'], 'mount', source))
    solid = _solid(regions, cutouts, mount, source)
    return Tool(name, material, tuple(regions), tuple(cutouts), mount, source,
                digest.hexdigest(), solid)


def _tool_material(spec, name: str, materials_file, digest, source: str) -> Material:
    """Return the tool's material: by name from ``materials_file`` (hashed too), or inline."""
    if isinstance(spec, str):
        # One read serves the parse and the content hash (the FEA cache key).
        try:
            raw = pathlib.Path(materials_file).read_bytes()
            materials_text = raw.decode()
        except (OSError, UnicodeDecodeError) as exc:
            raise ToolFileError('%s: cannot read: %s' % (materials_file, exc)) from exc
        digest.update(raw)
        materials = _materials(materials_text, str(materials_file))
        if spec not in materials:
            raise ToolFileError('%s: unknown material %r (shipped: %s)'
                                % (source, spec, sorted(materials)))
        return materials[spec]
    if isinstance(spec, dict):
        return _material(name + '-material', spec, source)
    raise ToolFileError('%s: material must be a name or a mapping' % source)


def _regions(specs, default_t: float, source: str) -> List[Region]:
    """Return the validated convex regions, each with its thickness."""
    if not isinstance(specs, list) or not specs:
        raise ToolFileError('%s: regions must be a non-empty list' % source)
    regions = []
    for i, spec in enumerate(specs):
        where = 'regions[%d]' % i
        if not isinstance(spec, dict) or 'polygon' not in spec:
            raise ToolFileError('%s: %s needs a polygon' % (source, where))
        poly = _polygon(spec['polygon'], where, source)
        if not _is_convex(poly):
            raise ToolFileError('%s: %s is not convex (split it into convex regions)'
                                % (source, where))
        t = default_t
        if 'thickness' in spec:
            t = _number(spec['thickness'], where + '.thickness', source)
            if t <= 0:
                raise ToolFileError('%s: %s.thickness must be > 0, got %r' % (source, where, t))
        regions.append(Region(tuple(poly), t))
    return regions


def _solid(regions, cutouts, mount, source: str):
    """Return the tool's outline (one polygon), checked against the mount."""
    solid = unary_union([Polygon(r.polygon) for r in regions])
    if cutouts:
        solid = solid.difference(unary_union([Polygon(c) for c in cutouts]))
    solid = shapely.set_precision(solid, 1e-9)
    if solid.is_empty or solid.area <= 0:
        raise ToolFileError('%s: the tool has zero area (cutouts remove everything?)' % source)
    if solid.geom_type != 'Polygon':
        raise ToolFileError('%s: the regions are disconnected (%d separate pieces); every '
                            'part must connect to the mount' % (source, len(solid.geoms)))
    clamped = solid.intersection(Polygon(mount))
    if clamped.area <= 1e-12:
        raise ToolFileError('%s: the mount lies outside the tool: no material is clamped'
                            % source)
    if clamped.area >= solid.area * (1 - 1e-9):
        raise ToolFileError('%s: the mount clamps the whole tool' % source)
    return solid


def _parse(text: str, source: str) -> Any:
    try:
        return load_yaml(text)
    except Exception as exc:  # noqa: B902 - any YAML error becomes a file error
        raise ToolFileError('%s: %s' % (source, yaml_problem(exc))) from exc


def _number(value: Any, key: str, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ToolFileError('%s: %s must be a number, got %r (%s)'
                            % (source, key, value, type(value).__name__))
    if not math.isfinite(value):
        raise ToolFileError('%s: %s must be finite, got %r' % (source, key, value))
    return float(value)


def _polygon(value: Any, key: str, source: str) -> List[Point2]:
    if not isinstance(value, list) or len(value) < 3:
        raise ToolFileError('%s: %s must be a list of at least 3 [x, y] points' % (source, key))
    pts = []
    for j, p in enumerate(value):
        if not isinstance(p, list) or len(p) != 2:
            raise ToolFileError('%s: %s point %d must be [x, y]' % (source, key, j))
        pts.append((_number(p[0], '%s[%d].x' % (key, j), source),
                    _number(p[1], '%s[%d].y' % (key, j), source)))
    poly = Polygon(pts)
    if not poly.is_valid:
        raise ToolFileError('%s: %s is self-intersecting or degenerate (%s)'
                            % (source, key, shapely.is_valid_reason(poly)))
    if poly.area <= 1e-12:
        raise ToolFileError('%s: %s has zero area' % (source, key))
    return pts


def _materials_path(value: Any, source: str) -> pathlib.Path:
    """Resolve a tool file's ``materials_file``: absolute, or from the tool file's folder."""
    if not isinstance(value, str) or not value.strip():
        raise ToolFileError('%s: materials_file must be a path to a materials YAML file'
                            % source)
    path = pathlib.Path(value).expanduser()
    if not path.is_absolute():
        folder = pathlib.Path(source).parent if pathlib.Path(source).is_file() else \
            pathlib.Path.cwd()
        path = folder / path
    return path


def _is_convex(pts: Sequence[Point2]) -> bool:
    poly = Polygon(pts)
    return poly.convex_hull.area <= poly.area * (1 + 1e-9)


def _material(name: str, spec: Any, source: str) -> Material:
    if not isinstance(spec, dict):
        raise ToolFileError('%s: material %r must be a mapping' % (source, name))
    required = ('youngs_modulus_pa', 'poissons_ratio', 'density_kg_m3', 'basquin_a',
                'basquin_b')
    for key in required:
        if key not in spec:
            raise ToolFileError('%s: material %r is missing %r' % (source, name, key))
    optional = ('ultimate_strength_pa', 'endurance_limit_pa')
    unknown = set(spec) - set(required) - set(optional)
    if unknown:
        raise ToolFileError('%s: material %r has unknown keys %s'
                            % (source, name, sorted(unknown)))
    values = {k: _number(spec[k], 'material.' + k, source) for k in spec}
    try:
        return Material(name=name, **values)
    except ValueError as exc:
        raise ToolFileError('%s: material %r: %s' % (source, name, exc)) from exc
