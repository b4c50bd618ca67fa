"""
Where DDS discovery reaches, which domain a graph is on, and whether DDS security holds.

ROS 2 Jazzy reads three variables when a context starts (``rcl_init``): the automatic
discovery range, the static peers, and the domain id. Unset, the range is ``SUBNET``: any
participant on the lab network and the same domain (0 by default) joins the graph and may
call a robot node's ``step``. The project's rule:

- every graph runs with discovery on the host (``LOCALHOST``) unless its config names a
  wider range (:func:`graph_environment`);
- every graph started by ``lifespan-bringup`` gets a domain id of its own, claimed by a
  lock file on the host, so that two graphs started at once never join
  (:class:`DomainLease`);
- a node that moves the real arm refuses a network-wide range unless DDS security is
  enforced or the operator waives it (:func:`network_exposure`, used by hardware_node).

No rclpy here: the functions read and write plain environment mappings.
"""

import errno
import fcntl
import os
import pathlib
from typing import Dict, Iterable, Mapping, Optional, Tuple

RANGE_VAR = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
PEERS_VAR = 'ROS_STATIC_PEERS'
DOMAIN_VAR = 'ROS_DOMAIN_ID'
#: the values rcl accepts for the range (rcl/discovery_options.h)
RANGES = ('LOCALHOST', 'SUBNET', 'OFF', 'SYSTEM_DEFAULT')
#: ranges that keep every packet on the host
HOST_RANGES = ('LOCALHOST', 'OFF')
DEFAULT_RANGE = 'LOCALHOST'
#: domain ids handed out to graphs: ROS 2's portable range on Linux is 0-101 (above it the
#: DDS ports meet the ephemeral ports); 0 is every stock install's default, so it is left
DOMAIN_POOL = range(1, 102)
#: where the claims live: one lock file per domain id, host-wide
LOCK_DIR_VAR = 'LIFESPAN_DOMAIN_LOCKS'
DEFAULT_LOCK_DIR = '/tmp/lifespan-ros-domains'
_LOOPBACK = ('localhost', '127.', '::1', 'ip6-localhost')


class DiscoveryError(ValueError):
    """A range, peer list or domain id that cannot be used; the message says why."""


def check_range(value: str) -> str:
    """Return ``value`` upper-cased if it is a range rcl knows; DiscoveryError otherwise."""
    text = str(value).strip().upper()
    if text not in RANGES:
        raise DiscoveryError('discovery range must be one of %s, got %r' % (
            ', '.join(RANGES), value))
    return text


def check_domain_id(value) -> int:
    """Return ``value`` as a domain id in [0, 232]; DiscoveryError otherwise."""
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 232:
        raise DiscoveryError('domain_id must be an integer in [0, 232] (or auto), got %r'
                             % (value,))
    return value


def graph_environment(discovery_range: Optional[str] = None,
                      static_peers: Iterable[str] = (),
                      domain_id: Optional[int] = None) -> Dict[str, str]:
    """
    Return the variables a graph's contexts start with.

    :param discovery_range: the config's range (None: :data:`DEFAULT_RANGE`).
    :param static_peers: hosts to reach beyond the range (none by default: the variable
        is set empty, so a peer list in the caller's shell is not inherited).
    :param domain_id: the graph's domain (None: left as it is).
    """
    env = {RANGE_VAR: check_range(discovery_range or DEFAULT_RANGE),
           PEERS_VAR: ';'.join(str(p) for p in static_peers)}
    if domain_id is not None:
        env[DOMAIN_VAR] = str(check_domain_id(domain_id))
    return env


def _is_loopback(peer: str) -> bool:
    return peer.strip().lower().startswith(_LOOPBACK)


def reach(environ: Mapping[str, str]) -> Tuple[bool, str]:
    """
    Return ``(host_only, why)`` for the discovery an environment gives a new context.

    Unset, Jazzy's range is ``SUBNET``; a static peer that is not a loopback address
    reaches beyond the host whatever the range.
    """
    raw = environ.get(RANGE_VAR, '')
    value = raw.strip().upper() or 'SYSTEM_DEFAULT'
    if value not in RANGES:
        return False, '%s=%r is not a range rcl knows (%s)' % (
            RANGE_VAR, raw, ', '.join(RANGES))
    if value not in HOST_RANGES:
        said = '%s=%s' % (RANGE_VAR, value) if raw.strip() else \
            '%s is not set (Jazzy then discovers the whole subnet)' % RANGE_VAR
        return False, said
    peers = [p for p in environ.get(PEERS_VAR, '').split(';') if p.strip()]
    far = [p for p in peers if not _is_loopback(p)]
    if value == 'LOCALHOST' and far:
        return False, '%s names hosts beyond this one (%s)' % (PEERS_VAR, ', '.join(far))
    return True, '%s=%s' % (RANGE_VAR, value)


def security_enabled(environ: Mapping[str, str]) -> bool:
    """Return whether SROS2's ``ROS_SECURITY_ENABLE`` asks for DDS security."""
    return environ.get('ROS_SECURITY_ENABLE', '').strip().lower() == 'true'


def security_enforced(environ: Mapping[str, str]) -> Tuple[bool, str]:
    """Return ``(enforced, why)``: SROS2's variables ask for enforced DDS security."""
    if not security_enabled(environ):
        return False, 'ROS_SECURITY_ENABLE is not true'
    if environ.get('ROS_SECURITY_STRATEGY', '').strip() != 'Enforce':
        return False, 'ROS_SECURITY_STRATEGY is not Enforce'
    keystore = environ.get('ROS_SECURITY_KEYSTORE', '').strip()
    if not keystore or not (pathlib.Path(keystore) / 'enclaves').is_dir():
        return False, 'ROS_SECURITY_KEYSTORE %s' % (
            'is not set' if not keystore else 'has no enclaves folder: %s' % keystore)
    return True, 'DDS security enforced (keystore %s)' % keystore


def network_exposure(environ: Mapping[str, str], waiver: str = '') -> Tuple[bool, str]:
    """
    Return ``(allowed, message)`` for a node whose services move the real arm.

    Allowed: discovery on the host; or beyond it with enforced DDS security; or beyond it
    with a waiver (the operator's reason, logged). Refused otherwise, saying what to set.
    """
    host_only, why = reach(environ)
    if host_only:
        return True, 'discovery on the host (%s)' % why
    enforced, security = security_enforced(environ)
    if enforced:
        return True, 'discovery beyond the host (%s), %s' % (why, security)
    if waiver.strip():
        return True, ('WAIVER: discovery beyond the host (%s) without DDS security (%s); '
                      'any participant on the network can move the arm. Reason given: %s'
                      % (why, security, waiver.strip()))
    return False, (
        'refusing to serve the arm to the network: %s and %s. Set %s=LOCALHOST to keep '
        'discovery on this host, or enforce DDS security (ROS_SECURITY_ENABLE=true, '
        'ROS_SECURITY_STRATEGY=Enforce, ROS_SECURITY_KEYSTORE=<a keystore from '
        'lifespan-keystore>), or pass network_waiver:="<your reason>" to run unsecured '
        'on purpose' % (why, security, RANGE_VAR))


class DomainLease:
    """
    A domain id held by this process for a graph's life: a locked file per id.

    The lock is an ``flock`` on ``<lock dir>/domain-<id>.lock``: it goes with the process,
    however it ends, so a crashed graph never leaves its domain taken. Child processes
    inherit the domain through the environment, not the lock.

    :param domain_id: the id held.
    :param handle: the open lock file (None for a requested id that is not claimed).
    """

    def __init__(self, domain_id: int, handle=None):
        self.domain_id = domain_id
        self._handle = handle

    @classmethod
    def claim(cls, requested=None, pool: Iterable[int] = DOMAIN_POOL,
              lock_dir: Optional[str] = None) -> 'DomainLease':
        """
        Claim ``requested`` (an id, which must be free), or the first free id of ``pool``.

        DiscoveryError when the requested id is held by another graph or none is free.
        """
        folder = pathlib.Path(lock_dir or os.environ.get(LOCK_DIR_VAR) or DEFAULT_LOCK_DIR)
        folder.mkdir(parents=True, exist_ok=True)
        ids = [check_domain_id(requested)] if requested is not None else list(pool)
        for domain_id in ids:
            handle = open(folder / ('domain-%d.lock' % domain_id), 'a+')
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                handle.close()
                if exc.errno not in (errno.EAGAIN, errno.EACCES):
                    raise
                continue
            handle.seek(0)
            handle.truncate()
            handle.write('%d\n' % os.getpid())
            handle.flush()
            return cls(domain_id, handle)
        if requested is not None:
            raise DiscoveryError("domain %d is taken by another of the project's graphs on "
                                 'this host (%s)' % (requested, folder))
        raise DiscoveryError('every domain id of %d-%d is taken on this host (%s)' % (
            min(ids), max(ids), folder))

    def release(self) -> None:
        """Give the id back (closing the file drops the lock)."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


class scoped_environ:
    """Set variables for a ``with`` block and put the old values back after it."""

    def __init__(self, updates: Mapping[str, str], environ=os.environ):
        self.updates, self.environ, self.saved = dict(updates), environ, {}

    def __enter__(self):
        for key, value in self.updates.items():
            self.saved[key] = self.environ.get(key)
            self.environ[key] = value
        return self

    def __exit__(self, *exc):
        for key, value in self.saved.items():
            if value is None:
                self.environ.pop(key, None)
            else:
                self.environ[key] = value
