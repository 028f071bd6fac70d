"""Scratch rows for jitted loops that LLVM knows to overlap no other memory (docs/design.md#numba).

A loop that reads some arrays and writes others is vectorised by LLVM behind run-time checks
that no written range overlaps a read one, one check per (written, read) pair, before every
run of the loop. Arrays from ``np.empty`` do not spare them: LLVM sees their data pointer
loaded from numba's memory-info record, of unknown origin. A row from `allocate` is numba's
runtime allocator called directly (``NRT_Allocate``, whose result LLVM knows to alias nothing),
so a loop that writes only such rows needs no check. Each row is freed with `release`.
"""
from __future__ import annotations

from . import jit  # noqa: F401  (numba's cache folder first)
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

#: the type `allocate` returns and `release` takes
ROW = types.CPointer(types.float64)


@intrinsic
def allocate(typingctx, n):
    """A row of n float64 (uninitialised; MemoryError if the allocation fails), for ``numba.carray(row, n)``."""
    def codegen(context, builder, signature, args):
        nbytes = builder.mul(args[0], ir.Constant(cgutils.intp_t, 8))
        return builder.bitcast(context.nrt.allocate(builder, nbytes), ir.DoubleType().as_pointer())
    return ROW(types.intp), codegen


@intrinsic
def release(typingctx, row):
    """Free a row of `allocate`."""
    def codegen(context, builder, signature, args):
        context.nrt.free(builder, builder.bitcast(args[0], cgutils.voidptr_t))
        return context.get_dummy_value()
    return types.void(ROW), codegen
