"""
The import rules of docs/architecture.md, checked on the source.

A package imports only what it may, and no core module imports rclpy.

Every import is found by walking the syntax tree, so an import inside a function counts.
"""

import ast
import pathlib
import subprocess

from project_paths import ROOT, SRC
import pytest

PROJECT = ('lifespan_tools', 'lifespan_fea', 'lifespan_sim', 'lifespan_policy',
           'lifespan_bringup_py', 'lifespan_interfaces')
ROS = ('rclpy', 'rcl_interfaces')
#: package: modules (top-level names) it must not import, from docs/architecture.md
FORBIDDEN = {
    # rclpy only in its one adapter, base_node.py (every node's main and parameters)
    'lifespan_tools': {'lifespan_fea', 'lifespan_sim', 'lifespan_policy',
                       'lifespan_bringup_py', 'scipy', 'pybullet', 'torch'},
    'lifespan_fea': {'lifespan_sim', 'lifespan_policy', 'lifespan_bringup_py', 'pybullet',
                     'torch'},
    'lifespan_sim': {'lifespan_fea', 'lifespan_policy', 'lifespan_bringup_py', 'torch'},
    'lifespan_policy': {'lifespan_bringup_py'},
    'lifespan_bringup_py': set(),
}


def imports_of(path: pathlib.Path):
    """Yield (line, top-level module) for every import in a file."""
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name.split('.')[0]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, node.module.split('.')[0]


def package_files(package: str):
    """Return the package's Python files and its tests' (setup.py aside)."""
    root = SRC / package
    return sorted(p for p in root.rglob('*.py') if p.name != 'setup.py')


@pytest.mark.parametrize('package', sorted(FORBIDDEN))
def test_packages_import_only_what_they_may(package):
    bad = []
    for path in package_files(package):
        is_adapter = path.name.endswith('_node.py') or package == 'lifespan_bringup_py'
        for line, module in imports_of(path):
            if module in FORBIDDEN[package] or (module in ROS and not is_adapter):
                bad.append('%s:%d imports %s' % (path.relative_to(ROOT), line, module))
    assert not bad, '\n'.join(bad)


def test_the_rules_catch_a_violation(tmp_path):
    """The checker itself finds an import hidden inside a function."""
    f = tmp_path / 'core.py'
    f.write_text('def f():\n    from lifespan_fea.rul import estimate_rul\n    import rclpy\n')
    assert {m for _, m in imports_of(f)} == {'lifespan_fea', 'rclpy'}


def test_base_node_is_the_only_rclpy_import_of_lifespan_tools():
    users = {p.name for p in package_files('lifespan_tools')
             if any(m in ROS for _, m in imports_of(p))}
    assert users == {'base_node.py'}, users


def test_messages_are_the_only_interface_import_of_lifespan_tools():
    users = {p.name for p in package_files('lifespan_tools')
             if any(m in ('lifespan_interfaces', 'geometry_msgs') for _, m in imports_of(p))}
    assert users <= {'messages.py', 'test_history.py'}, users


def test_no_file_cites_a_design_document_outside_the_repository():
    files = subprocess.run(['git', 'ls-files'], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    citing = [f for f in files if f.endswith(('.py', '.md', '.yaml', '.msg', '.srv', '.txt'))
              and (ROOT / f).is_file() and 'DESIGN.md' in (ROOT / f).read_text()
              and f != 'tests/test_architecture.py']
    assert not citing, citing
    assert (ROOT / 'docs' / 'architecture.md').is_file()


def test_each_package_declares_what_it_imports_from_the_project():
    """package.xml names every project package that the package's own modules import."""
    missing = []
    for package in FORBIDDEN:
        xml = (SRC / package / 'package.xml').read_text()
        used = {m for p in (SRC / package / package).rglob('*.py') for _, m in imports_of(p)}
        for dep in sorted(used & set(PROJECT) - {package}):
            if '<exec_depend>%s</exec_depend>' % dep not in xml:
                missing.append('%s uses %s' % (package, dep))
    assert not missing, missing


#: Functions of the packages still over MAX_LINES (issue: a newcomer's project), with their
#: length today: none may grow, none may join, and one made short must leave this list.
MAX_LINES = 60
KNOWN_LONG: dict = {}


def long_functions():
    """Return {path:name: lines} of the packages' functions over MAX_LINES (tests aside)."""
    out = {}
    for package in FORBIDDEN:
        for path in package_files(package):
            if 'test' in path.relative_to(SRC / package).parts[0]:
                continue
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    lines = node.end_lineno - node.lineno + 1
                    if lines > MAX_LINES:
                        out['%s:%s' % (path.relative_to(SRC), node.name)] = lines
    return out


def test_no_function_grows_past_60_lines():
    found = long_functions()
    new = {k: v for k, v in found.items() if k not in KNOWN_LONG}
    grown = {k: v for k, v in found.items() if k in KNOWN_LONG and v > KNOWN_LONG[k]}
    gone = sorted(set(KNOWN_LONG) - set(found))
    assert not new, 'functions over %d lines: %s' % (MAX_LINES, new)
    assert not grown, 'known long functions that grew: %s' % grown
    assert not gone, 'now at most %d lines, take them off KNOWN_LONG: %s' % (MAX_LINES, gone)


def module_graph(roots):
    """
    Return {module: the project modules it imports} over the packages under ``roots``.

    ``roots``: (package directory, package name) pairs. An import inside a function counts;
    ``from a import b`` imports ``a.b`` when that is a module. The import of a package's
    own ``__init__`` by its modules (Python's, implicit) is not an edge.
    """
    files = {}
    for root, package in roots:
        for path in sorted(root.rglob('*.py')):
            parts = (package,) + path.relative_to(root).with_suffix('').parts
            files['.'.join(parts[:-1] if parts[-1] == '__init__' else parts)] = path
    graph = {}
    for name, path in files.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                deps.update(a.name for a in node.names if a.name in files)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                deps.update({node.module} & set(files))
                deps.update(m for m in ('%s.%s' % (node.module, a.name) for a in node.names)
                            if m in files)
        graph[name] = deps - {name}
    return graph


def cycles(graph):
    """Return the import cycles of a module graph: its strongly connected components > 1."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle_among_the_packages_modules():
    roots = [(SRC / p / p, p) for p in PROJECT if (SRC / p / p).is_dir()]
    graph = module_graph(roots)
    assert 'lifespan_sim.tasks' in graph and len(graph) > 50
    assert not cycles(graph), 'import cycles: %s' % cycles(graph)


def test_the_cycle_check_finds_a_cycle_through_a_function(tmp_path):
    pkg = tmp_path / 'toy'
    pkg.mkdir()
    (pkg / '__init__.py').write_text('')
    (pkg / 'a.py').write_text('from toy import b\n')
    (pkg / 'b.py').write_text('def f():\n    from toy.c import g\n')
    (pkg / 'c.py').write_text('import toy.a\n')
    (pkg / 'd.py').write_text('from toy import a\n')
    assert cycles(module_graph([(pkg, 'toy')])) == [['toy.a', 'toy.b', 'toy.c']]


def visits(fn, *args, **kwargs):
    """
    Count, per module file, the times control comes into it from another file.

    A call into a file and a return into it from a callee in another file both count;
    the dict maps each file name to ``(calls, returns from lifespan_fea modules)``.
    """
    import collections
    import sys
    calls, returns = collections.Counter(), collections.Counter()

    def path(frame):
        return pathlib.Path(frame.f_code.co_filename) if frame is not None else None

    def profile(frame, event, arg):
        back = frame.f_back
        if back is None or path(back) == path(frame):
            return
        if event == 'call':
            calls[path(frame).name] += 1
        elif event == 'return' and path(frame).parent.name == 'lifespan_fea':
            returns[path(back).name] += 1
    sys.setprofile(profile)
    try:
        fn(*args, **kwargs)
    finally:
        sys.setprofile(None)
    return {name: (calls[name], returns[name]) for name in set(calls) | set(returns)}


@pytest.mark.parametrize('full_map', [False, True])
def test_one_history_through_estimate_rul_returns_to_rul_py_at_most_twice(tmp_path, full_map):
    """The FEA fast path takes the history once: search and bounds never call the model."""
    from lifespan_fea.bench import sliding_history
    from lifespan_fea.rul import estimate_rul, FeaConfig, ToolModel
    for config in (FeaConfig(), FeaConfig(model='plate')):
        model = ToolModel.from_id('tool1', config, cache_dir=tmp_path)
        history = sliding_history()
        reference = estimate_rul(model, history, full_map=full_map)
        seen = visits(estimate_rul, model, history, full_map=full_map)
        assert seen['rul.py'] == (1, 2), seen['rul.py']
        # The model is entered only from rul.py: once (with its own helpers' returns).
        assert seen['tool_model.py'][0] == 1
        if not full_map:
            assert seen['search.py'][0] >= 1 and seen['bounds.py'][0] >= 1
        again = estimate_rul(model, history, full_map=full_map)
        assert (again.rul, again.weakest_element) == (reference.rul, reference.weakest_element)
