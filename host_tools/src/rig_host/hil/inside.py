"""Inside the rig environment: run the sessions of a sessions.json, write their statuses.

``python -m rig_host.hil.inside SESSIONS.json STATUS.json`` is what
:func:`rig_host.hil.session.run_sessions` starts in the VM (or the host's namespace).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from rig_host.errors import RigError
from rig_host.hil.session import load_specs, run_session


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: python -m rig_host.hil.inside SESSIONS.json STATUS.json", file=sys.stderr)
        return 2
    spec_file, status_file = map(Path, argv)
    statuses: list[int] = []
    try:
        for spec in load_specs(spec_file):
            statuses.append(run_session(spec))
    except RigError as exc:
        print(f"rig session: error: {exc}", file=sys.stderr)
        statuses.append(exc.exit_code)
    except KeyboardInterrupt:
        print("rig session: interrupted", file=sys.stderr)
        statuses.append(130)
    tmp = status_file.with_suffix(".tmp")
    tmp.write_text(json.dumps(statuses))
    tmp.replace(status_file)
    return max(statuses, default=0)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
