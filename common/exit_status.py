"""Exit status of every shipsim command, service and run: one enum, one meaning per value.

May touch: nothing.

The values are the process exit codes users and scripts see (docs/reference/exit-status.md):

- ``OK`` (0): done; a run that completed its mission without contact;
- ``GOAL_NOT_MET`` (1): a run that ended in a collision, stuck or at its time limit, or a query
  that nothing answered;
- ``USAGE`` (2): bad usage or a bad input file (one line per problem, no traceback);
- ``INFRA`` (3): an infrastructure failure: a process died, a lockstep timeout, a network
  that cannot be reached (the message names what failed);
- ``INTERRUPTED`` (130): stopped by SIGINT/SIGTERM (the shell's 128 + SIGINT).
"""

from __future__ import annotations

from enum import IntEnum


class ExitStatus(IntEnum):
    """A process exit status; an ``int``, so ``return ExitStatus.USAGE`` and ``sys.exit`` work."""

    OK = 0
    GOAL_NOT_MET = 1
    USAGE = 2
    INFRA = 3
    INTERRUPTED = 130
