"""
Every path, link, make target and command the docs name exists.

Read: the root README and CHANGELOG, every Markdown file under docs/, and every package
README. Checked:

- relative Markdown links (``[text](path#anchor)``), from the linking file's folder;
- backticked paths (``docs/...``, ``scripts/x.py``, ``config/y.yaml``...): from the
  repository's root, the file's folder or the file's package (a package README's
  ``config/...`` is the package's); placeholders (``<run>``, ``*``, ``OUT/``) and the
  outputs of runs (``out/...``) are not paths to check;
- ``make <target>``: a target of the Makefile;
- ``lifespan-*`` commands and ``ros2 run <package> <executable>``: console scripts of the
  packages' setup.py.
"""

import pathlib
import re

from project_paths import ROOT as REPO
import pytest

DOCS = sorted([REPO / 'README.md', REPO / 'CHANGELOG.md', REPO / 'scripts' / 'README.md']
              + list((REPO / 'docs').rglob('*.md'))
              + list((REPO / 'ros_ws' / 'src').glob('*/README.md')))
LINK = re.compile(r'\[[^\]]*\]\(([^)\s]+)\)')
TICKS = re.compile(r'`([^`\n]+)`')
PATH = re.compile(r'^(?:\./)?(?:[\w.-]+/)+[\w.-]+/?$'
                  r'|^[\w.-]+\.(?:py|yaml|yml|md|sh|json|msg|srv|txt|cfg|xml)$')
PLACEHOLDER = re.compile(r'[<>*{}$]|\.\.\.|_min/max'
                         r'|^(?:out|OUT|out_dir|/tmp|~|/work|/dev|/proc|/opt|/usr|/etc'
                         r'|share)(?:/|$)'
                         r'|^https?:|^[A-Z_]+/'
                         # ROS types of other packages, gym ids and topics, a docker image
                         r'|^(?:std_srvs|std_msgs|geometry_msgs|sensor_msgs|visualization_msgs'
                         r'|lifespan|universalrobots)/'
                         # the keystore's layout (lifespan-keystore writes it)
                         r'|^(?:enclaves|private|public)/')
#: files that runs write (a report's, a keystore's), named by the docs as outputs
OUTPUTS = {'paper.md', 'report.json', 'report.md', 'summary.md', 'permissions.xml',
           'governance.xml'}
ROOTS_SEARCHED = ('', 'ros_ws/src', 'ros_ws/src/lifespan_bringup_py', 'ros_ws/src/lifespan_sim',
                  'ros_ws/src/lifespan_fea', 'ros_ws/src/lifespan_policy',
                  'ros_ws/src/lifespan_tools', 'ros_ws/src/lifespan_interfaces')


def package_of(doc: pathlib.Path) -> pathlib.Path:
    """Return the package folder a doc lies in, or the repository root."""
    parts = doc.relative_to(REPO).parts
    if len(parts) > 3 and parts[:2] == ('ros_ws', 'src'):
        return REPO / 'ros_ws' / 'src' / parts[2]
    return REPO


def tracked_names() -> set:
    """Return the base names of the repository's files (a module named alone: tasks.py)."""
    return {p.name for p in REPO.rglob('*') if p.is_file()
            and not any(part in ('build', 'install', 'log', '.venv', '.git')
                        for part in p.relative_to(REPO).parts)}


NAMES = tracked_names()


def exists(name: str, doc: pathlib.Path) -> bool:
    """Return whether ``name`` names a file or folder from any place a reader would look."""
    name = name.rstrip('/').removeprefix('./')
    if '/' not in name:
        return name in NAMES or name in OUTPUTS
    if re.search(r'(^|/)(msg|srv)/\w+$', name):        # an interface: its .msg / .srv file
        kind = name.split('/')[-2]
        name = '%s.%s' % (name.removeprefix('lifespan_interfaces/'), kind)
        return (REPO / 'ros_ws' / 'src' / 'lifespan_interfaces' / name).exists()
    package = package_of(doc)
    bases = [doc.parent, package, package / package.name] + [REPO / r for r in ROOTS_SEARCHED]
    for base in bases:
        if (base / name).exists():
            return True
    # a module named by its package path inside a package (lifespan_sim/base.py)
    return any((REPO / 'ros_ws' / 'src' / p / name).exists()
               or (REPO / 'ros_ws' / 'src' / p / p / name).exists()
               for p in ('lifespan_bringup_py', 'lifespan_sim', 'lifespan_fea',
                         'lifespan_policy', 'lifespan_tools'))


def make_targets() -> set:
    text = (REPO / 'Makefile').read_text()
    return set(re.findall(r'^([\w-]+):', text, re.M))


def console_scripts() -> dict:
    """Return {executable: package} of every package's setup.py."""
    out = {}
    for setup in (REPO / 'ros_ws' / 'src').glob('*/setup.py'):
        for name in re.findall(r"'([\w-]+) = [\w.]+:main'", setup.read_text()):
            out[name] = setup.parent.name
    return out


def relative(doc: pathlib.Path) -> str:
    return str(doc.relative_to(REPO))


@pytest.mark.parametrize('doc', DOCS, ids=relative)
def test_links_lead_to_files(doc):
    text = doc.read_text()
    missing = []
    for target in LINK.findall(text):
        if re.match(r'^(https?:|mailto:|#)', target):
            continue
        path = target.split('#')[0]
        if path and not (doc.parent / path).exists():
            missing.append(target)
    assert not missing, '%s links to missing files: %s' % (relative(doc), missing)


@pytest.mark.parametrize('doc', DOCS, ids=relative)
def test_named_paths_exist(doc):
    missing = []
    for token in TICKS.findall(doc.read_text()):
        token = token.strip()
        if ' ' in token or PLACEHOLDER.search(token) or not PATH.match(token):
            continue
        if not exists(token, doc):
            missing.append(token)
    assert not missing, '%s names missing paths: %s' % (relative(doc), sorted(set(missing)))


@pytest.mark.parametrize('doc', DOCS, ids=relative)
def test_named_commands_exist(doc):
    text = doc.read_text()
    targets, scripts = make_targets(), console_scripts()
    bad = []
    for token in TICKS.findall(text):
        words = token.split()
        if len(words) >= 2 and words[0] == 'make' and not words[1].startswith(('-', '<')) \
                and '=' not in words[1]:
            if words[1] not in targets:
                bad.append(token)
        if words and re.fullmatch(r'lifespan-[\w-]+', words[0]) and words[0] not in scripts:
            bad.append(token)
        if len(words) >= 4 and words[:2] == ['ros2', 'run'] and not words[2].startswith('<'):
            if scripts.get(words[3]) != words[2] and words[3] not in ('--help',):
                bad.append(token)
    assert not bad, '%s names commands that do not exist: %s' % (relative(doc), bad)


def test_the_docs_are_read():
    """The checks above see the docs (a glob that finds nothing would pass them all)."""
    assert len(DOCS) >= 10 and REPO / 'README.md' in DOCS
    assert {'demo', 'test', 'setup'} <= make_targets()
    assert console_scripts().get('lifespan-train') == 'lifespan_policy'


def test_every_script_is_named_by_a_doc_or_a_make_target():
    """scripts/ holds no orphan: each file is named by a doc, the Makefile or a script."""
    scripts = sorted(p for p in (REPO / 'scripts').rglob('*')
                     if p.is_file() and p.suffix in ('.py', '.sh'))
    assert len(scripts) > 20
    sources = [(d, d.read_text()) for d in DOCS + [REPO / 'Makefile']]
    sources += [(p, p.read_text()) for p in scripts]
    orphans = [str(p.relative_to(REPO)) for p in scripts
               if not any(str(p.relative_to(REPO)) in text
                          for source, text in sources if source != p)]
    assert not orphans, 'scripts no doc or make target names: %s' % orphans


def test_the_readmes_stay_short_enough_to_guide():
    """The root README fits in 200 lines, each package README (a reference) in 300."""
    assert len((REPO / 'README.md').read_text().splitlines()) <= 200
    packages = sorted((REPO / 'ros_ws' / 'src').glob('*/README.md'))
    assert len(packages) >= 6
    long = {str(p.relative_to(REPO)): n for p in packages
            if (n := len(p.read_text().splitlines())) > 300}
    assert not long, 'package READMEs over 300 lines: %s' % long
