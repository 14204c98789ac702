"""Atomic operations on the first element of an int64 array, so that the threads of one
parallel region can hand work over inside it (numba has none; these are LLVM's atomics).

The orderings are the C++ memory model's: a thread's writes before `fetch_add_acq_rel` or
`store_release` are seen by a thread after its `fetch_add_acq_rel` or `load_acquire` of the
same counter, once it reads the value written. On x86 the acquire and release orderings cost
nothing; they also keep the compiler from moving the region's plain loads and stores across
them (a spin loop on a plain load could be hoisted into an endless one).
"""
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic


def _first_element(context, builder, signature, args):
    return context.make_array(signature.args[0])(context, builder, args[0]).data


def _is_int64_array(ty):
    return isinstance(ty, types.Array) and ty.dtype == types.int64


@intrinsic
def fetch_add_acq_rel(typingctx, counter):
    """counter[0] += 1 atomically, as a release of this thread's writes and an acquire of
    those released before; returns the value before (each value goes to one thread)."""
    if not _is_int64_array(counter):
        return None

    def codegen(context, builder, signature, args):
        ptr = _first_element(context, builder, signature, args)
        return builder.atomic_rmw("add", ptr, ir.Constant(ir.IntType(64), 1), "acq_rel")
    return types.int64(counter), codegen


@intrinsic
def load_acquire(typingctx, counter):
    """counter[0], read atomically; the writes released before the value read are seen."""
    if not _is_int64_array(counter):
        return None

    def codegen(context, builder, signature, args):
        ptr = _first_element(context, builder, signature, args)
        return builder.load_atomic(ptr, "acquire", 8)
    return types.int64(counter), codegen


@intrinsic
def store_release(typingctx, counter, value):
    """counter[0] = value atomically, releasing this thread's writes before it."""
    if not _is_int64_array(counter) or not isinstance(value, types.Integer):
        return None

    def codegen(context, builder, signature, args):
        ptr = _first_element(context, builder, signature, args)
        v = context.cast(builder, args[1], signature.args[1], types.int64)
        builder.store_atomic(v, ptr, "release", 8)
        return context.get_dummy_value()
    return types.void(counter, value), codegen


@njit(cache=True)
def wait_until_set(flag):
    """Spin until flag[0] != 0 (load_acquire): the writes released before it are seen after.
    For waits of microseconds inside one parallel region (a futex sleep costs more)."""
    while load_acquire(flag) == 0:
        pass
