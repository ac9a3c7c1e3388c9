"""Atomic operations on int64 array entries, for compiled kernels shared by threads.

numba has no atomics for CPU code; these three intrinsics emit LLVM's own atomic instructions.
The batch (:mod:`catenary_pin.ik.batch`) uses them so that its kernel threads never need the
GIL between chunks: a thread claims the next chunk with :func:`fetch_add` on a shared counter,
writes its rows, and publishes them with :func:`store_release` on the chunk's flag; the thread
that confirms the rows by FK reads the flag with :func:`load_acquire`, which makes the rows'
writes visible to it (release/acquire ordering, on any CPU, not only x86's strong ordering).
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


def _pointer(context, builder, aryty, ary, idx):
    arr = context.make_array(aryty)(context, builder, ary)
    return cgutils.get_item_pointer(context, builder, aryty, arr, [idx])


@intrinsic
def fetch_add(typingctx, arr, idx, value):
    """``arr[idx] += value`` as one atomic step; returns the entry's value before."""
    if not (isinstance(arr, types.Array) and arr.dtype == types.int64):
        return None
    sig = types.int64(arr, types.intp, types.int64)

    def codegen(context, builder, signature, args):
        ptr = _pointer(context, builder, signature.args[0], args[0], args[1])
        return builder.atomic_rmw("add", ptr, args[2], "seq_cst")

    return sig, codegen


@intrinsic
def store_release(typingctx, arr, idx, value):
    """``arr[idx] = value`` with release ordering: every write before it is visible to a thread
    that reads this value with :func:`load_acquire`."""
    if not (isinstance(arr, types.Array) and arr.dtype == types.int64):
        return None
    sig = types.void(arr, types.intp, types.int64)

    def codegen(context, builder, signature, args):
        ptr = _pointer(context, builder, signature.args[0], args[0], args[1])
        builder.store_atomic(args[2], ptr, "release", 8)
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def load_acquire(typingctx, arr, idx):
    """``arr[idx]`` with acquire ordering (the reading side of :func:`store_release`)."""
    if not (isinstance(arr, types.Array) and arr.dtype == types.int64):
        return None
    sig = types.int64(arr, types.intp)

    def codegen(context, builder, signature, args):
        ptr = _pointer(context, builder, signature.args[0], args[0], args[1])
        return builder.load_atomic(ptr, "acquire", 8)

    return sig, codegen
