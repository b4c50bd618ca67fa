"""
``lifespan-keystore``: a DDS Security keystore for the hardware graph, made as SROS2 makes one.

For a robot graph whose discovery reaches the network, ROS 2's security (SROS2) has every
participant prove who it is (a certificate from the keystore's CA) and what it may do (a
permissions document signed by the same CA). This command writes SROS2's layout::

    KEYSTORE/public/ca.cert.pem            the CA (identity_ca / permissions_ca link to it)
    KEYSTORE/private/ca.key.pem            its key (keep it off the robot PC)
    KEYSTORE/enclaves/governance.xml, .p7s the domain's rules, signed
    KEYSTORE/enclaves/lifespan/<node>/     one enclave per node of the graph:
        cert.pem key.pem                   its identity (CN=/lifespan/<node>)
        identity_ca.cert.pem permissions_ca.cert.pem governance.p7s
        permissions.xml permissions.p7s    what it may publish and subscribe, signed

with ``openssl`` (prime256v1 keys, SHA-256 certificates, S/MIME signatures of the XML) and
the documents in the form of the OMG DDS Security schemas. The governance refuses
unauthenticated participants and encrypts discovery and data on the graph's domain. The
permissions let only the graph's clients (``learner_node``, ``policy_node`` and the trial
runner) call ``hardware_node``'s ``reset``/``step``, and only the trial runner its
``~/clear_fault`` and fea_node's ledger (``~/record_execution``); the orchestrator's own
enclave may only discover.

Use it on a stock Jazzy install (the PyPI wheels' Fast DDS has no security built in)::

    lifespan-keystore create ~/lifespan_keystore --domain-id 42
    export ROS_SECURITY_KEYSTORE=~/lifespan_keystore ROS_SECURITY_ENABLE=true
    export ROS_SECURITY_STRATEGY=Enforce ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
    lifespan-bringup hardware_trial --domain-id 42 --set ...     # processes mode

``lifespan-bringup`` gives each process ``--enclave /lifespan/<node>`` when security is
enabled; the trial runner takes ``--ros-args --enclave /lifespan/trial_runner``.
"""

import argparse
import dataclasses
import datetime
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
from typing import Dict, Iterable, List, Tuple
from xml.sax.saxutils import escape

from lifespan_tools.cli import command

#: the enclaves' common root
ROOT = '/lifespan'
#: the orchestrator's own participant (readiness: discovery only)
BRINGUP = 'lifespan_bringup'
#: ROS 2's parameter services, served by every node under its own name
PARAMETER_SERVICES = ('describe_parameters', 'get_parameter_types', 'get_parameters',
                      'get_type_description', 'list_parameters', 'set_parameters',
                      'set_parameters_atomically')


@dataclasses.dataclass(frozen=True)
class Access:
    """
    What one enclave may do, in ROS names relative to the graph's namespace.

    :param serves: services it answers. ``~`` stands for its own node name.
    :param calls: services it calls.
    :param publishes: topics it publishes.
    """

    serves: Tuple[str, ...] = ()
    calls: Tuple[str, ...] = ()
    publishes: Tuple[str, ...] = ()


#: the hardware graph's rights, one line per node
GRAPH: Dict[str, Access] = {
    'hardware_node': Access(serves=('reset', 'step', '~/clear_fault'),
                            publishes=('~/wrench', '~/joint_states', '~/object_pose',
                                       '~/door_state')),
    'fea_node': Access(serves=('estimate_rul', '~/record_execution'),
                       publishes=('~/damage_markers', '~/tool_broken')),
    'learner_node': Access(calls=('reset', 'step', 'estimate_rul')),
    'policy_node': Access(calls=('reset', 'step', 'estimate_rul')),
    'trial_runner': Access(calls=('reset', 'step', 'estimate_rul',
                                  'hardware_node/clear_fault', 'fea_node/record_execution')),
    BRINGUP: Access(),
}


def _ros_name(name: str, node: str, namespace: str) -> str:
    """Return ``name`` fully qualified without its leading slash (``~`` is the node)."""
    name = name.replace('~', node)
    return '/'.join(p for p in (namespace.strip('/'), name) if p)


def dds_topics(node: str, access: Access, namespace: str = '') -> Tuple[List[str],
                                                                        List[str]]:
    """
    Return ``(publish, subscribe)``: the DDS topics of ``node`` with ``access``.

    A ROS topic ``/a/b`` is the DDS topic ``rt/a/b``; a service ``/a/s`` is a request topic
    ``rq/a/sRequest`` (the caller writes it) and a reply topic ``rr/a/sReply`` (the server
    writes it). Every node also writes ``rt/rosout`` and ``rt/parameter_events``, reads
    the latter, serves its parameter services, and shares ``ros_discovery_info``.
    """
    own = [_ros_name('~/%s' % s, node, namespace) for s in PARAMETER_SERVICES]
    serves = [_ros_name(s, node, namespace) for s in access.serves] + own
    calls = [_ros_name(s, node, namespace) for s in access.calls]
    publish = ['ros_discovery_info', 'rt/rosout', 'rt/parameter_events']
    publish += ['rt/%s' % _ros_name(t, node, namespace) for t in access.publishes]
    publish += ['rr/%sReply' % s for s in serves] + ['rq/%sRequest' % s for s in calls]
    subscribe = ['ros_discovery_info', 'rt/parameter_events']
    subscribe += ['rq/%sRequest' % s for s in serves] + ['rr/%sReply' % s for s in calls]
    return publish, subscribe


def _topics(names: Iterable[str], indent: str) -> str:
    return '\n'.join('%s<topic>%s</topic>' % (indent, escape(n)) for n in names)


def permissions_xml(node: str, domain_id: int, not_before: datetime.datetime,
                    not_after: datetime.datetime, namespace: str = '') -> str:
    """Return ``node``'s permissions document (OMG DDS Security, default DENY)."""
    publish, subscribe = dds_topics(node, GRAPH[node], namespace)
    stamp = '%Y-%m-%dT%H:%M:%S'
    subject = 'CN=%s/%s' % (ROOT, node)
    return '\n'.join([
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
        'xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/'
        'omg_shared_ca_permissions.xsd">',
        '  <permissions>',
        '    <grant name="%s/%s">' % (ROOT, node),
        '      <subject_name>%s</subject_name>' % escape(subject),
        '      <validity>',
        '        <not_before>%s</not_before>' % not_before.strftime(stamp),
        '        <not_after>%s</not_after>' % not_after.strftime(stamp),
        '      </validity>',
        '      <allow_rule>',
        '        <domains>',
        '          <id>%d</id>' % domain_id,
        '        </domains>',
        '        <publish>',
        '          <topics>',
        _topics(publish, '            '),
        '          </topics>',
        '        </publish>',
        '        <subscribe>',
        '          <topics>',
        _topics(subscribe, '            '),
        '          </topics>',
        '        </subscribe>',
        '      </allow_rule>',
        '      <default>DENY</default>',
        '    </grant>',
        '  </permissions>',
        '</dds>', ''])


def governance_xml(domain_id: int) -> str:
    """Return the domain's governance: authenticated participants only, all encrypted."""
    return '\n'.join([
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
        'xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/'
        'omg_shared_ca_governance.xsd">',
        '  <domain_access_rules>',
        '    <domain_rule>',
        '      <domains>',
        '        <id>%d</id>' % domain_id,
        '      </domains>',
        '      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>',
        '      <enable_join_access_control>true</enable_join_access_control>',
        '      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>',
        '      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>',
        '      <rtps_protection_kind>SIGN</rtps_protection_kind>',
        '      <topic_access_rules>',
        '        <topic_rule>',
        '          <topic_expression>*</topic_expression>',
        '          <enable_discovery_protection>true</enable_discovery_protection>',
        '          <enable_liveliness_protection>true</enable_liveliness_protection>',
        '          <enable_read_access_control>true</enable_read_access_control>',
        '          <enable_write_access_control>true</enable_write_access_control>',
        '          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>',
        '          <data_protection_kind>ENCRYPT</data_protection_kind>',
        '        </topic_rule>',
        '      </topic_access_rules>',
        '    </domain_rule>',
        '  </domain_access_rules>',
        '</dds>', ''])


def _openssl(*args: str, cwd=None) -> None:
    """Run openssl; RuntimeError with its own message when it fails."""
    exe = shutil.which('openssl')
    if exe is None:
        raise RuntimeError('openssl is not installed (apt install openssl)')
    done = subprocess.run([exe, *args], capture_output=True, text=True, cwd=cwd)
    if done.returncode != 0:
        raise RuntimeError('openssl %s failed: %s' % (args[0], done.stderr.strip()))


def _sign(document: pathlib.Path, signed: pathlib.Path, ca_cert: pathlib.Path,
          ca_key: pathlib.Path) -> None:
    """Sign an XML document as S/MIME (text, detached), as SROS2 does."""
    _openssl('smime', '-sign', '-text', '-in', str(document), '-out', str(signed),
             '-signer', str(ca_cert), '-inkey', str(ca_key), '-md', 'sha256')


def _key(path: pathlib.Path) -> None:
    _openssl('ecparam', '-name', 'prime256v1', '-genkey', '-noout', '-out', str(path))
    path.chmod(0o600)


def _link(target: str, link: pathlib.Path) -> None:
    if link.is_symlink() or link.exists():
        link.unlink()
    link.symlink_to(target)


def create_ca(keystore: pathlib.Path, days: int) -> Tuple[pathlib.Path, pathlib.Path]:
    """Write the keystore's CA once (kept if present); return its cert and key."""
    public, private = keystore / 'public', keystore / 'private'
    public.mkdir(parents=True, exist_ok=True)
    private.mkdir(parents=True, exist_ok=True)
    private.chmod(0o700)
    cert, key = public / 'ca.cert.pem', private / 'ca.key.pem'
    if not (cert.is_file() and key.is_file()):
        _key(key)
        _openssl('req', '-x509', '-new', '-key', str(key), '-out', str(cert), '-days',
                 str(days), '-sha256', '-subj', '/CN=lifespan_keystore_ca',
                 '-addext', 'basicConstraints=critical,CA:TRUE',
                 '-addext', 'keyUsage=critical,keyCertSign,cRLSign,digitalSignature')
    for role in ('identity_ca', 'permissions_ca'):
        _link('ca.cert.pem', public / ('%s.cert.pem' % role))
        _link('ca.key.pem', private / ('%s.key.pem' % role))
    return cert, key


def create_enclave(keystore: pathlib.Path, node: str, domain_id: int, days: int,
                   namespace: str = '') -> pathlib.Path:
    """Write ``node``'s enclave (identity, permissions, governance); return its folder."""
    ca_cert, ca_key = keystore / 'public' / 'ca.cert.pem', keystore / 'private' / 'ca.key.pem'
    folder = keystore / 'enclaves' / ROOT.strip('/') / node
    folder.mkdir(parents=True, exist_ok=True)
    key, cert = folder / 'key.pem', folder / 'cert.pem'
    _key(key)
    with tempfile.TemporaryDirectory() as tmp:
        csr = pathlib.Path(tmp) / 'request.csr'
        subject = '/CN=%s' % ('%s/%s' % (ROOT, node)).replace('/', '\\/')
        _openssl('req', '-new', '-key', str(key), '-out', str(csr), '-subj', subject)
        _openssl('x509', '-req', '-in', str(csr), '-CA', str(ca_cert), '-CAkey', str(ca_key),
                 '-CAcreateserial', '-CAserial', str(pathlib.Path(tmp) / 'ca.srl'),
                 '-days', str(days), '-sha256', '-out', str(cert))
    now = datetime.datetime.now(datetime.timezone.utc).replace(microsecond=0)
    xml = folder / 'permissions.xml'
    xml.write_text(permissions_xml(node, domain_id, now, now + datetime.timedelta(days=days),
                                   namespace))
    _sign(xml, folder / 'permissions.p7s', ca_cert, ca_key)
    depth = '../' * (len(ROOT.strip('/').split('/')) + 1)
    for name, target in (('identity_ca.cert.pem', '%s../public/ca.cert.pem' % depth),
                         ('permissions_ca.cert.pem', '%s../public/ca.cert.pem' % depth),
                         ('governance.p7s', '%sgovernance.p7s' % depth)):
        _link(target, folder / name)
    return folder


def create(keystore, domain_id: int, namespace: str = '', days: int = 365,
           nodes: Iterable[str] = tuple(GRAPH)) -> List[pathlib.Path]:
    """
    Write the whole keystore for the graph on ``domain_id``; return the enclave folders.

    The CA is kept if the keystore has one (new enclaves join the same keystore); the
    governance and every named enclave are written again.
    """
    if not 0 <= int(domain_id) <= 232:
        raise ValueError('domain id must be in [0, 232], got %r' % domain_id)
    if not 1 <= int(days) <= 36500:
        raise ValueError('days must be in [1, 36500], got %r' % days)
    unknown = sorted(set(nodes) - set(GRAPH))
    if unknown:
        raise ValueError('no enclave is defined for %s (known: %s)' % (
            ', '.join(unknown), ', '.join(GRAPH)))
    keystore = pathlib.Path(keystore).expanduser()
    cert, key = create_ca(keystore, days)
    enclaves = keystore / 'enclaves'
    enclaves.mkdir(parents=True, exist_ok=True)
    (enclaves / 'governance.xml').write_text(governance_xml(int(domain_id)))
    _sign(enclaves / 'governance.xml', enclaves / 'governance.p7s', cert, key)
    return [create_enclave(keystore, node, int(domain_id), int(days), namespace)
            for node in nodes]


def enclave_of(kind: str) -> str:
    """Return the enclave a node kind runs in (``--ros-args --enclave``)."""
    return '%s/%s' % (ROOT, kind)


@command('lifespan-keystore')
def main(argv=None) -> int:
    """Command-line entry (see the module docstring)."""
    parser = argparse.ArgumentParser(
        prog='lifespan-keystore', description='Make the DDS Security keystore of the '
        'hardware graph (SROS2 layout, openssl).')
    sub = parser.add_subparsers(dest='command', required=True)
    make = sub.add_parser('create', help='write the CA, governance and every enclave')
    make.add_argument('keystore', help='the keystore folder (made if missing)')
    make.add_argument('--domain-id', type=int, required=True,
                      help="the graph's DDS domain (lifespan-bringup --domain-id)")
    make.add_argument('--namespace', default='', help="the graph's namespace")
    make.add_argument('--days', type=int, default=365, help='validity of the certificates')
    make.add_argument('--nodes', nargs='+', default=list(GRAPH), choices=list(GRAPH),
                      help='the enclaves to write (default: all)')
    args = parser.parse_args(argv)
    try:
        folders = create(args.keystore, args.domain_id, args.namespace, args.days,
                         args.nodes)
    except (ValueError, RuntimeError, OSError) as exc:
        print('lifespan-keystore: %s' % exc, file=sys.stderr)
        return 2
    for folder in folders:
        print(folder)
    print('export ROS_SECURITY_KEYSTORE=%s ROS_SECURITY_ENABLE=true '
          'ROS_SECURITY_STRATEGY=Enforce' % os.path.abspath(args.keystore))
    return 0


if __name__ == '__main__':
    sys.exit(main())
