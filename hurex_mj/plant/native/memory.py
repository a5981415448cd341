"""Raw memory access for the compiled callbacks: numba intrinsics on mjModel/mjData addresses.

Loads of doubles and pointers at byte addresses, typed pointers to the doubles an
mjModel/mjData pointer field points to, acquire/release int64 words
for the batch's spinning worker, and a call of ``void f(const mjModel*, mjData*)`` by its
address (MuJoCo's ``mj_step``). Importing this module imports numba.
"""

from __future__ import annotations

import numba
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

_jit = numba.njit(cache=True, nogil=True, _nrt=False)


@intrinsic
def _load_f64(typingctx, address):
    def codegen(context, builder, signature, args):
        return builder.load(builder.inttoptr(args[0], ir.DoubleType().as_pointer()))
    return types.float64(types.uint64), codegen


@intrinsic
def _load_u64(typingctx, address):
    def codegen(context, builder, signature, args):
        return builder.load(builder.inttoptr(args[0], ir.IntType(64).as_pointer()))
    return types.uint64(types.uint64), codegen


@intrinsic
def _f64_pointer(typingctx, address):
    """The address as a ``double*``, which compiled code indexes like an array."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], ir.DoubleType().as_pointer())
    return types.CPointer(types.float64)(types.uint64), codegen


@_jit
def _view(struct, offset):
    """The doubles the pointer field at `offset` in the struct points to, as a typed pointer
    (indexed like an array, without bounds or a length)."""
    return _f64_pointer(_load_u64(struct + numba.uint64(offset)))


@intrinsic
def _load_acquire(typingctx, address):
    """An int64 read that compiled code re-reads every time (atomic, acquire)."""
    def codegen(context, builder, signature, args):
        pointer = builder.inttoptr(args[0], ir.IntType(64).as_pointer())
        return builder.load_atomic(pointer, "acquire", 8)
    return types.int64(types.uint64), codegen


@intrinsic
def _store_release(typingctx, address, value):
    def codegen(context, builder, signature, args):
        pointer = builder.inttoptr(args[0], ir.IntType(64).as_pointer())
        builder.store_atomic(args[1], pointer, "release", 8)
        return context.get_dummy_value()
    return types.void(types.uint64, types.int64), codegen


@intrinsic
def _call_step(typingctx, function, model, data):
    """Call ``void f(const mjModel*, mjData*)`` at address `function` (MuJoCo's mj_step)."""
    def codegen(context, builder, signature, args):
        pointer = ir.IntType(8).as_pointer()
        kind = ir.FunctionType(ir.VoidType(), [pointer, pointer])
        target = builder.inttoptr(args[0], kind.as_pointer())
        builder.call(target, [builder.inttoptr(args[1], pointer), builder.inttoptr(args[2], pointer)])
        return context.get_dummy_value()
    return types.void(types.uint64, types.uint64, types.uint64), codegen
