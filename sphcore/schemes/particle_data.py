"""The data of the lagrangian particle models: structures of arrays and the constants of their loops.

What each holds, and how the Verlet list's tables are laid out, is the module doc of
`particle_loops` (the jitted loops over them); kept apart from it so that the models name these
types without importing numba (`sphcore.jit`).
"""
from __future__ import annotations

import collections

Fluid = collections.namedtuple("Fluid", "x1 x2 u ids")
Walls = collections.namedtuple("Walls", "x1 x2 ub db yw src")
#: vcol[c + K1], vshift[c + K1]: column and x1 shift of virtual column c
#: reach: the cutoff with a margin of 1e-9 (5e4 times the rounding of the positions), so that
#: rounding never drops a candidate, plus the Verlet skin
Grid = collections.namedtuple("Grid", "nc1 nc2 K1 w1 w2 y0 period vcol vshift reach")
#: cutoff^2, 1/h^2, C, sigma V/h^2, exp clamp (>= EXP_MIN), Morris's regulariser c h^2
Consts = collections.namedtuple("Consts", "cut2 inv_h2 C gamma_scale x_min reg_h2")
Layout = collections.namedtuple("Layout", "m1 n_rows n_w u_bottom u_top")
Table = collections.namedtuple("Table", "offs span w wv gsum cnt")
#: colstart[c]: first particle of column c (colstart[nc1] = n); part[c, o]: where part o (column
#: c + o) of block c's buffer starts; end[c]: where the buffer ends; home[a, o]: where particle a is
#: in part o of block c - o, c its column
Blocks = collections.namedtuple("Blocks", "colstart part end home")
