"""Calling a C function by its address from numba-compiled code.

``call_c(address, (arg, ...))`` calls ``int f(...)`` at ``address`` (an integer), passing
each array argument as a pointer to its first element and each integer as a C ``int``. The
address is a run-time argument, not a constant baked into the compiled code, so kernels that
use it stay cacheable on disk (numba refuses to cache a function that holds a ctypes pointer
as a global). The caller answers for the function's signature: nothing here can check it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

from ifrecon.exceptions import MissingDependency

try:
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic
except ImportError as err:  # pragma: no cover - exercised only without the extra
    raise MissingDependency("ifrecon.kinematics", "robots") from err


def _typed_call(typingctx: Any, address: Any, args: Any) -> Any:
    """``int32 f(args...)`` at integer ``address``: arrays as data pointers, integers as int."""
    if not isinstance(address, types.Integer) or not isinstance(args, types.BaseTuple):
        return None
    arg_types: tuple[Any, ...] = args.types  # type: ignore[attr-defined]  # Tuple, UniTuple
    if not all(isinstance(t, (types.Array, types.Integer)) for t in arg_types):
        return None
    signature = types.int32(address, args)

    def codegen(context: Any, builder: Any, sig: Any, llargs: Any) -> Any:
        pointer, c_int = ir.IntType(8).as_pointer(), ir.IntType(32)
        addr, packed = llargs
        values, c_types = [], []
        for k, ty in enumerate(sig.args[1].types):
            value = builder.extract_value(packed, k)
            if isinstance(ty, types.Array):
                data = context.make_array(ty)(context, builder, value).data
                values.append(builder.bitcast(data, pointer))
                c_types.append(pointer)
            else:
                values.append(context.cast(builder, value, ty, types.int32))
                c_types.append(c_int)
        function = builder.inttoptr(addr, ir.FunctionType(c_int, c_types).as_pointer())
        return builder.call(function, values)

    return signature, codegen


call_c = cast(Callable[[int, tuple[Any, ...]], int], intrinsic(_typed_call))
call_c.__doc__ = _typed_call.__doc__
