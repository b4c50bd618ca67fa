"""
A writer that never stops, to be killed mid-write by tests/test_atomic_writes.py.

Usage: python writer_child.py MODE TARGET [CACHE_DIR]. It writes TARGET once, prints
``ready``, then writes it again and again until it is killed (so the kill always meets a
complete earlier version, however slow the machine):

- ``atomic``: :func:`lifespan_tools.atomic.atomic_write` of 4 MB payloads, each one
  self-checking (a header with its length and SHA-256);
- ``ledger``: executions recorded in a :class:`lifespan_fea.ledger.DamageLedger`;
- ``cache``: :meth:`lifespan_fea.response.ResponseBasis.save` of tool1's responses.
"""

import hashlib
import itertools
import os
import sys


def main() -> None:
    mode, target = sys.argv[1], sys.argv[2]
    if mode == 'atomic':
        from lifespan_tools.atomic import atomic_write
        for i in itertools.count():
            body = os.urandom(16) * (4 << 16)
            header = b'%d %s\n' % (len(body), hashlib.sha256(body).hexdigest().encode())
            atomic_write(target, header + body)
            if i == 0:
                print('ready', flush=True)
    from lifespan_fea.bench import sliding_history
    from lifespan_fea.ledger import DamageLedger
    from lifespan_fea.rul import ToolModel
    model = ToolModel.from_id('tool1', cache_dir=sys.argv[3])
    if mode == 'ledger':
        ledger = DamageLedger(target, model)
        history = sliding_history(60, 0.6)
        ledger.record(history)
        print('ready', flush=True)
        while True:
            ledger.record(history)
    model.basis.save(target)
    print('ready', flush=True)
    while True:
        model.basis.save(target)


if __name__ == '__main__':
    main()
