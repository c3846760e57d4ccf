"""Borrowed array views for compiled loops: the same data, no reference counting.

Numba counts references to every array it passes around: inside a loop, each argument handed
to an inlined function (the terrain's surface formulas, the soil laws, the rigid-body helpers)
and each field read from a NamedTuple is an atomic increment and decrement of the array's
``meminfo`` (``NRT_incref``/``NRT_decref``) wherever its refcount pruning cannot pair them.
Measured with ``perf`` on the detailed vehicle's sub-step loop (issue 14): those two functions
took ~10 % of it. Their first test is for a null ``meminfo``, which returns at once; a
*borrowed* view is the same array with that pointer null, so every count on it is a test and a
return instead of an atomic operation. Arithmetic is untouched: results are bit-identical.

Use only for arrays whose owner outlives the compiled call that borrows them (its own
arguments), and never let a borrowed view escape that call (return it, store it in a
container or structure): nothing keeps its memory alive.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


def _borrow_value(context, builder, typ, value):
    """``value`` of numba type ``typ`` with every array in it (through nested tuples)
    given a null meminfo and parent."""
    if isinstance(typ, types.Array):
        ary = context.make_array(typ)(context, builder, value=value)
        ary.meminfo = cgutils.get_null_value(ary.meminfo.type)
        ary.parent = cgutils.get_null_value(ary.parent.type)
        return ary._getvalue()
    if isinstance(typ, types.BaseTuple):
        out = value
        for i, item_type in enumerate(typ):
            item = builder.extract_value(value, i)
            out = builder.insert_value(
                out, _borrow_value(context, builder, item_type, item), i)
        return out
    return value


@intrinsic
def borrowed(typingctx, value):
    """``value`` (an array, or a tuple / NamedTuple holding arrays, nested) as borrowed views:
    the same type and data, null ``meminfo`` (compiled code only; see the module notes)."""

    def codegen(context, builder, signature, args):
        return _borrow_value(context, builder, signature.args[0], args[0])

    return value(value), codegen
