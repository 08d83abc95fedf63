"""A wall clock for compiled code: :func:`now_ns`, CLOCK_MONOTONIC in nanoseconds
(the clock of Python's ``time.perf_counter_ns`` on Linux), callable from njit
functions, so that a step loop can time its own phases (about 35 ns a call).

It calls the C library's ``clock_gettime`` by name, so compiled code that uses it
can be cached (the symbol is resolved when the cached code is loaded, not baked
in as an address, as a ctypes function pointer would be).
"""
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from .compiled import compiled

_CLOCK_MONOTONIC = 1


@intrinsic
def _monotonic_ns(typingctx):
    def codegen(context, builder, signature, args):
        i32 = ir.IntType(32)
        i64 = ir.IntType(64)
        timespec = ir.LiteralStructType([i64, i64])
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(i32, [i32, timespec.as_pointer()]),
                                            "clock_gettime")
        ts = cgutils.alloca_once(builder, timespec)
        builder.call(fn, [ir.Constant(i32, _CLOCK_MONOTONIC), ts])
        zero = ir.Constant(i32, 0)
        sec = builder.load(builder.gep(ts, [zero, zero]))
        nsec = builder.load(builder.gep(ts, [zero, ir.Constant(i32, 1)]))
        return builder.add(builder.mul(sec, ir.Constant(i64, 1_000_000_000)), nsec)
    return types.int64(), codegen


@compiled()
def now_ns():
    """Monotonic wall-clock time [ns]."""
    return _monotonic_ns()
