r"""What a run records while it steps (docs/design.md#the-run-driver): the wall series, the
snapshots and the stopping rule.

At every step an integrator (`sphcore.integrators`) calls :func:`observe`, a jitted function
that writes the wall velocity and Laplacian of the step into the series, stores the snapshot
rows whose step it is, and applies the stopping rule, eq. (18) of the paper:
max_i |mu <Lap u>_i - gradP| <= tol after at least one step, or t_max.

The wall series keeps steps 0..10 and then every `stride`-th step in a buffer
of `TAIL` rows; when the buffer fills, every other row is dropped and the
stride doubles, so a series never exceeds ~2000 points whatever the run's
length. The wall velocity of a step is the affine functional of the layer
velocities given by `sphcore.slip`.
"""
from __future__ import annotations

import collections

from . import jit  # noqa: F401  (numba's cache folder first)
import numba
import numpy as np

from .stops import CONVERGED, RUNNING, T_MAX

HEAD = 11  # steps 0..10 always kept
TAIL = 1024  # decimated buffer length (series <= HEAD + TAIL + 1 points)

#: everything observe() writes: wall series (head, tail, last; counters = [n_tail, stride]),
#: snapshots (snaps[0..2] = u, lap, u_std of the layers at snap_steps), the wall functionals
#: (wall_idx, wall_w, wall_off: u_wall[side] = wall_w . u[wall_idx] + wall_off; lap_idx: the
#: layer whose mu <Lap u> is the wall's) and the time window (window_steps = [first step, first
#: step of its second half], -1: no window; window_sum[half] = sum of the layer velocities over
#: the half's steps, window_count[half] their number)
Record = collections.namedtuple("Record", "head tail last counters snap_steps snaps wall_idx wall_w wall_off lap_idx "
                                "window_steps window_sum window_count")


def make_record(walls, lap_idx, n_layers: int, snap_steps, window_steps=(-1, -1)) -> Record:
    """A Record for layers of size n_layers; walls = (bottom, top) functionals (idx, w, offset);
    window_steps = (first step of the time window, first step of its second half) or (-1, -1)."""
    width = max(len(w[0]) for w in walls)
    wall_idx = np.zeros((2, width), np.int64)
    wall_w = np.zeros((2, width))
    for side, (idx, w, _) in enumerate(walls):
        wall_idx[side, :len(idx)] = idx
        wall_w[side, :len(w)] = w
    steps = np.asarray(snap_steps, np.int64)
    return Record(np.zeros((HEAD, 5)), np.zeros((TAIL, 5)), np.zeros(5), np.array([0, 1], np.int64), steps,
                  np.zeros((3, steps.size, n_layers)), wall_idx, wall_w,
                  np.array([w[2] for w in walls], dtype=float), np.asarray(lap_idx, np.int64),
                  np.asarray(window_steps, np.int64), np.zeros((2, n_layers)), np.zeros(2, np.int64))


@numba.njit(cache=True)
def _store(k, last, head, tail, counters):
    """Keep step k (the row `last`) in the head (k <= 10) or, every stride-th step, in the tail."""
    if k < HEAD:
        head[k, :] = last
        return
    stride = counters[1]
    if (k - HEAD) % stride != 0:
        return
    n_tail = counters[0]
    if n_tail == tail.shape[0]:  # compact: keep every other entry, double the stride
        half = n_tail // 2
        for i in range(half):
            tail[i, :] = tail[2 * i, :]
        n_tail = half
        stride *= 2
        counters[1] = stride
        if (k - HEAD) % stride != 0:
            counters[0] = n_tail
            return
    tail[n_tail, :] = last
    counters[0] = n_tail + 1


@numba.njit(cache=True)
def observe(rec, k, t, u, lap, u_std, residual, tol, max_steps):
    """Record step k at time t (layer velocities u, mu <Lap u> lap and row std u_std,
    empty for 1D) and apply the stopping rule; returns CONVERGED, T_MAX or RUNNING."""
    rec.last[0] = t
    for side in range(2):
        uw = rec.wall_off[side]
        for j in range(rec.wall_idx.shape[1]):
            uw += rec.wall_w[side, j] * u[rec.wall_idx[side, j]]
        rec.last[1 + 2 * side] = uw
        rec.last[2 + 2 * side] = lap[rec.lap_idx[side]]
    _store(k, rec.last, rec.head, rec.tail, rec.counters)
    if 0 <= rec.window_steps[0] <= k:
        half = 1 if k >= rec.window_steps[1] else 0
        rec.window_sum[half] += u
        rec.window_count[half] += 1
    for s in range(rec.snap_steps.shape[0]):
        if rec.snap_steps[s] == k:
            rec.snaps[0, s] = u
            rec.snaps[1, s] = lap
            if u_std.shape[0] == u.shape[0]:
                rec.snaps[2, s] = u_std
    if k >= 1 and residual <= tol:
        return CONVERGED
    if k >= max_steps:
        return T_MAX
    return RUNNING


def series(rec: Record, steps: int, final_row=None) -> np.ndarray:
    """The recorded wall series (n, 5): t, u_wall, lap_wall, u_wall_top, lap_wall_top. final_row
    (the state after the loop) is appended unless the series already ends at its time."""
    n_tail = int(rec.counters[0])
    rows = [rec.head[:min(steps + 1, HEAD)], rec.tail[:n_tail]]
    last = rec.last if final_row is None else np.asarray(final_row, dtype=float)
    ends = rows[1][-1] if n_tail else rows[0][-1]
    if ends[0] != last[0]:
        rows.append(last[None, :])
    return np.concatenate(rows)
