"""One compiled reference to a tuple of arrays, for calls made on every step.

Numba types a tuple or NamedTuple argument in Python on every call (~5 µs for a handful of
arrays, more for a NamedTuple); a structure reference is one pointer to unbox (~1 µs). A
:class:`Held` wraps a tuple once (:func:`hold`); compiled code reads it as ``held.value``.
The arrays are the caller's, not copies: writes through either side are seen by the other.
"""

from __future__ import annotations

from numba import njit, types
from numba.experimental import structref
from numba.extending import overload


@structref.register
class HeldType(types.StructRef):
    """Numba type of :class:`Held` (one field, ``value``)."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class Held(structref.StructRefProxy):
    """A value (a tuple of arrays) behind one compiled reference (field ``value``)."""


structref.define_boxing(HeldType, Held)


def _new_held(value):
    raise NotImplementedError("compiled only: see hold")


@overload(_new_held)
def _new_held_impl(value):
    typ = HeldType([("value", value)])

    def build(value):
        st = structref.new(typ)
        st.value = value
        return st

    return build


@njit(cache=True)
def hold(value):
    """``value`` behind one compiled reference (:class:`Held`; the same arrays)."""
    return _new_held(value)
