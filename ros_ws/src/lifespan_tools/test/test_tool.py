"""The tool library: built-in tools, user files, and clear errors for bad files."""

from lifespan_tools.tool import builtin_tool_ids, load_materials, load_tool, ToolFileError
from lifespan_tools.yaml_io import load_yaml
import pytest
import shapely

GOOD = """
name: user_tool
thickness: 0.004
material: asa
regions:
  - polygon: [[-0.01, -0.01], [0.01, -0.01], [0.01, 0.08], [-0.01, 0.08]]
  - polygon: [[-0.05, 0.08], [0.05, 0.08], [0.05, 0.09], [-0.05, 0.09]]
    thickness: 0.006
mount:
  polygon: [[-0.01, -0.01], [0.01, -0.01], [0.01, 0.01], [-0.01, 0.01]]
"""


def test_yaml_exponents_load_as_numbers():
    assert load_yaml('a: 1e62\nb: 2.0e9\nc: 2E9\nd: -3e-4\ne: .5e1') == {
        'a': 1e62, 'b': 2.0e9, 'c': 2e9, 'd': -3e-4, 'e': 5.0}


def test_builtin_tools_load_and_fit_the_tasks():
    ids = builtin_tool_ids()
    assert {'tool1', 'tool2', 'tool3', 'tool4', 'tool1_notched', 'tool2_notched'} <= set(ids)
    for tool_id in ids:
        tool = load_tool(tool_id)
        minx, miny, maxx, maxy = tool.solid.bounds
        size = max(maxx - minx, maxy - miny)
        assert 0.10 <= size <= 0.25, (tool_id, size)
        assert tool.material.name == 'asa'
        assert tool.mount_polygon.contains(shapely.Point(0.0, 0.0))


def test_user_file_loads_like_builtin(tmp_path):
    path = tmp_path / 'mine.yaml'
    path.write_text(GOOD)
    tool = load_tool(str(path))
    assert tool.name == 'user_tool' and len(tool.regions) == 2
    assert tool.regions[1].thickness_m == 0.006 and tool.regions[0].thickness_m == 0.004


@pytest.mark.parametrize('edit,message', [
    (lambda t: t.replace('name: user_tool\n', ''), "missing required key 'name'"),
    (lambda t: t.replace('thickness: 0.004', 'thickness: 0'), 'thickness must be > 0'),
    (lambda t: t.replace('    thickness: 0.006', '    thickness: -0.001'), 'must be > 0'),
    (lambda t: t.replace('thickness: 0.004', 'thickness: "0.004"'), 'must be a number'),
    (lambda t: t.replace('[0.01, 0.08], [-0.01, 0.08]]',
                         '[0.01, 0.08], [0.0, 0.02], [-0.01, 0.08]]'), 'not convex'),
    (lambda t: t.replace('[[-0.01, -0.01], [0.01, -0.01], [0.01, 0.08], [-0.01, 0.08]]',
                         '[[-0.01, -0.01], [0.01, 0.08], [0.01, -0.01], [-0.01, 0.08]]'),
     'self-intersecting'),
    (lambda t: t.replace('[[-0.05, 0.08], [0.05, 0.08], [0.05, 0.09], [-0.05, 0.09]]',
                         '[[-0.05, 0.10], [0.05, 0.10], [0.05, 0.11], [-0.05, 0.11]]'),
     'disconnected'),
    (lambda t: t.replace('  polygon: [[-0.01, -0.01], [0.01, -0.01], [0.01, 0.01], '
                         '[-0.01, 0.01]]',
                         '  polygon: [[0.2, 0.2], [0.3, 0.2], [0.3, 0.3]]'), 'mount lies outside'),
    (lambda t: t.replace('material: asa', 'material: {youngs_modulus_pa: 2.0e9, '
                         'poissons_ratio: 0.5, density_kg_m3: 1000, basquin_a: 1e62, '
                         'basquin_b: 8}'), r'poissons_ratio must lie in \(-1, 0.5\)'),
    (lambda t: t.replace('material: asa', 'material: {youngs_modulus_pa: "2.0e9", '
                         'poissons_ratio: 0.3, density_kg_m3: 1000, basquin_a: 1e62, '
                         'basquin_b: 8}'), 'must be a number'),
    (lambda t: t.replace('material: asa', 'material: unobtainium'), 'unknown material'),
    (lambda t: 'regions: [', 'not YAML at line'),
])
def test_bad_files_get_clear_errors(tmp_path, edit, message):
    path = tmp_path / 'bad.yaml'
    path.write_text(edit(GOOD))
    with pytest.raises(ToolFileError, match=message) as info:
        load_tool(str(path))
    assert str(path) in str(info.value)


def test_unknown_tool_and_missing_file():
    with pytest.raises(ToolFileError, match='unknown tool'):
        load_tool('tool99')
    with pytest.raises(ToolFileError, match='no such tool file'):
        load_tool('/nonexistent/tool.yaml')


def test_load_materials_gives_what_the_tools_get_by_name(tmp_path):
    """The shipped materials file: each built-in tool's named material, field by field."""
    shipped = load_materials()
    assert load_tool('tool1').material == shipped['asa']
    bad = tmp_path / 'materials.yaml'
    bad.write_text('asa: {youngs_modulus_pa: -1}\n')
    with pytest.raises(ToolFileError, match='materials.yaml'):
        load_materials(bad)
    with pytest.raises(ToolFileError, match='cannot read'):
        load_materials(tmp_path / 'none.yaml')


def test_the_shipped_tool_files_are_what_their_generator_writes(tmp_path):
    """scripts/generate/make_builtin_tools.py writes every built-in tool file, byte for byte."""
    import pathlib
    import runpy

    from lifespan_tools.tool import TOOLS_DIR
    script = pathlib.Path(__file__).resolve().parents[4] / 'scripts' / 'generate' / \
        'make_builtin_tools.py'
    runpy.run_path(str(script))['main'](tmp_path)
    written = sorted(p.name for p in tmp_path.glob('*.yaml'))
    assert written == sorted(p.name for p in TOOLS_DIR.glob('*.yaml'))
    for name in written:
        assert (tmp_path / name).read_text() == (TOOLS_DIR / name).read_text(), name
