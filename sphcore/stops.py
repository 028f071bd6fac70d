"""Why a run stops (docs/design.md#the-run-driver): the codes the integrators' loops return and
the names a run records in ``stop_reason``.

A leaf: the jitted loops (`sphcore.record`, `sphcore.integrators`), the driver and the run
record (`sphcore.result`) share it, none of them through another.
"""
from __future__ import annotations

import enum


class Stop(enum.IntEnum):
    """Why a run stopped (RUNNING: the chunk ended, call advance again)."""

    RUNNING = -1
    CONVERGED = 0  # eq. (18): max |mu <Lap u> - gradP| <= tol
    T_MAX = 1  # t reached t_max first
    DIVERGED = 2  # a non-finite or unbounded state: the last finite one is kept
    FIRST_STEP_ONLY = 3  # a scheme that is singular after the first step (continuous TAK)


#: the names of the stop reasons, indexed by their code
REASONS = tuple(s.name.lower() for s in Stop if s >= 0)
#: the codes as plain ints, for the jitted loops
RUNNING, CONVERGED, T_MAX, DIVERGED = int(Stop.RUNNING), int(Stop.CONVERGED), int(Stop.T_MAX), int(Stop.DIVERGED)
