"""Array records: frozen dataclasses of arrays that share leading batch axes.

An :class:`ArrayRecord` states which of its fields carry the batch axes (the trajectory times,
and samples x times for dispersed vehicles) in the type of each field:

- :data:`PerPoint` (an ``np.ndarray``): shape ``batch_shape``, one value per point;
- :data:`PerItem` (an ``np.ndarray``): shape ``batch_shape + (n_items,)``, per tank or per
  mode;
- an :class:`ArrayRecord` subclass: a nested record of the same batch shape;
- any other field (names, the source, the vehicle extent) is the same for every point and is
  carried along unchanged.

The batch operations (:meth:`~ArrayRecord.take`, :meth:`~ArrayRecord.concat`,
:meth:`~ArrayRecord.reshape`, :meth:`~ArrayRecord.flatten`, :meth:`~ArrayRecord.tile`) are
defined here once, from that statement, for every record; the constructor checks that the
batch arrays agree on the batch shape.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Annotated, Any, Callable, Sequence, TypeVar, cast, get_type_hints

import numpy as np
from numpy.typing import ArrayLike

from .._compare import ArrayEq, values_equal

__all__ = ["ArrayRecord", "PerPoint", "PerItem"]


@dataclass(frozen=True)
class _Trailing:
    """Annotation metadata: the axes of a batch array after the batch axes."""

    ndim: int


#: A batch array of shape ``batch_shape`` (one value per point).
PerPoint = Annotated[np.ndarray, _Trailing(0)]
#: A batch array of shape ``batch_shape + (n_items,)`` (per tank, per mode).
PerItem = Annotated[np.ndarray, _Trailing(1)]

R = TypeVar("R", bound="ArrayRecord")


Layout = tuple[tuple[tuple[str, int], ...], tuple[str, ...], tuple[str, ...]]
_LAYOUTS: dict[type, Layout] = {}


def _layout(cls: type) -> Layout:
    """``(batch arrays as (name, trailing ndim), nested records, other fields)`` of ``cls``
    (read from the field types once per class)."""
    got = _LAYOUTS.get(cls)
    if got is not None:
        return got
    arrays, records, static = [], [], []
    hints = get_type_hints(cls, include_extras=True)
    for f in dataclasses.fields(cls):
        kind = hints[f.name]
        trailing = [m.ndim for m in getattr(kind, "__metadata__", ()) if isinstance(m, _Trailing)]
        if trailing:
            arrays.append((f.name, trailing[0]))
        elif isinstance(kind, type) and issubclass(kind, ArrayRecord):
            records.append(f.name)
        elif kind is np.ndarray:
            raise TypeError(f"{cls.__name__}.{f.name}: an array field of an ArrayRecord is "
                            "PerPoint or PerItem")
        else:
            static.append(f.name)
    out = _LAYOUTS[cls] = (tuple(arrays), tuple(records), tuple(static))
    return out


class ArrayRecord(ArrayEq):
    """Base of the array records: batch shape and batch operations from the field metadata.

    Subclasses are ``@dataclass(frozen=True, eq=False)``; their :data:`PerPoint` and
    :data:`PerItem` fields are the batch arrays, their :class:`ArrayRecord` fields nested
    records (module docstring).  Equality is field-wise (:class:`gnc_slosh._compare.ArrayEq`).
    """

    __slots__ = ()

    def __post_init__(self) -> None:
        shape = self.batch_shape
        arrays, records, _ = _layout(type(self))
        for name, e in arrays:
            a = getattr(self, name)
            if not isinstance(a, np.ndarray) or a.shape[:a.ndim - e] != shape or a.ndim < e:
                raise ValueError(f"{type(self).__name__}.{name}: shape {np.shape(a)} does not "
                                 f"have the batch shape {shape} (+ {e} trailing axes)")
        for name in records:
            if getattr(self, name).batch_shape != shape:
                raise ValueError(f"{type(self).__name__}.{name}: batch shape "
                                 f"{getattr(self, name).batch_shape} differs from {shape}")

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """The leading shape shared by the batch arrays (``(n_t,)``, ``(S, n_t)``, ...)."""
        arrays, records, _ = _layout(type(self))
        if arrays:
            name, e = arrays[0]
            a = getattr(self, name)
            return tuple(a.shape[:a.ndim - e])
        return getattr(self, records[0]).batch_shape

    def arrays(self) -> dict[str, np.ndarray]:
        """Every batch array, those of nested records under ``"<record>.<name>"``.

        Returns
        -------
        dict of str to ndarray
            In field order (the arrays themselves, not copies).
        """
        arrays, records, _ = _layout(type(self))
        out = {n: getattr(self, n) for n, _ in arrays}
        for r in records:
            out.update({f"{r}.{k}": v for k, v in getattr(self, r).arrays().items()})
        return out

    def _map(self: R, fn: Callable[[np.ndarray], np.ndarray]) -> R:
        """The record with ``fn`` applied to every batch array (nested records included)."""
        arrays, records, _ = _layout(type(self))
        new: dict[str, Any] = {n: fn(getattr(self, n)) for n, _ in arrays}
        new.update({n: getattr(self, n)._map(fn) for n in records})
        return dataclasses.replace(cast(Any, self), **new)

    def take(self: R, indices: ArrayLike, *, axis: int = 0) -> R:
        """The points at integer ``indices`` along one batch axis.

        Parameters
        ----------
        indices : array_like of int
            Indices along ``axis`` (as :func:`numpy.take`; a scalar drops the axis).
        axis : int, optional
            A batch axis (negative counts from the last batch axis).

        Returns
        -------
        ArrayRecord
            The same record type; every batch array indexed, the other fields kept.
        """
        ax = self._batch_axis(axis)
        idx = np.asarray(indices)
        return self._map(lambda a: np.take(a, idx, axis=ax))

    @classmethod
    def concat(cls: type[R], records: Sequence[R], *, axis: int = 0) -> R:
        """The points of ``records`` one after the other along a batch axis.

        Parameters
        ----------
        records : sequence of ArrayRecord
            At least one, of this type, with equal non-batch fields (names, source) and
            batch shapes that differ along ``axis`` only.
        axis : int, optional
            A batch axis (negative counts from the last batch axis).

        Returns
        -------
        ArrayRecord
            The concatenated record.

        Raises
        ------
        ValueError
            No records, or records whose non-batch fields differ.
        """
        if not records:
            raise ValueError(f"{cls.__name__}.concat needs at least one record")
        first = records[0]
        ax = first._batch_axis(axis)
        arrays, nested, static = _layout(cls)
        for name in static:
            for r in records[1:]:
                if not values_equal(getattr(r, name), getattr(first, name)):
                    raise ValueError(f"{cls.__name__}.concat: '{name}' differs between the "
                                     f"records ({getattr(first, name)!r}, {getattr(r, name)!r})")
        new: dict[str, Any] = {n: np.concatenate([getattr(r, n) for r in records], axis=ax)
                               for n, _ in arrays}
        new.update({n: type(getattr(first, n)).concat([getattr(r, n) for r in records],
                                                      axis=ax) for n in nested})
        return dataclasses.replace(cast(Any, first), **new)

    def reshape(self: R, shape: int | tuple[int, ...]) -> R:
        """The same points with the batch axes reshaped (C order; one entry may be -1).

        Parameters
        ----------
        shape : int or tuple of int
            The new batch shape, of the same number of points.

        Returns
        -------
        ArrayRecord
            Every batch array of shape ``shape + its trailing shape``.
        """
        old = self.batch_shape
        n = int(np.prod(old, dtype=int))
        new_shape = _resolve(shape, n)
        lead = len(old)
        return self._map(lambda a: np.reshape(a, new_shape + a.shape[lead:]))

    def flatten(self: R) -> R:
        """The same points on one batch axis (C order): ``reshape(-1)``.

        Returns
        -------
        ArrayRecord
            Batch shape ``(prod(batch_shape),)``.
        """
        return self.reshape(-1)

    def tile(self: R, reps: int | tuple[int, ...]) -> R:
        """``reps`` copies of the record along new leading batch axes.

        Parameters
        ----------
        reps : int or tuple of int
            The leading shape added (``tile(S)`` of a record of batch shape ``(n_t,)`` has
            batch shape ``(S, n_t)``, every sample a copy of the record).

        Returns
        -------
        ArrayRecord
            Writable copies (not broadcast views).
        """
        lead = tuple(np.atleast_1d(np.asarray(reps, int)).tolist())
        return self._map(lambda a: np.broadcast_to(a, lead + a.shape).copy())

    def _batch_axis(self, axis: int) -> int:
        nb = len(self.batch_shape)
        ax = axis + nb if axis < 0 else axis
        if not 0 <= ax < nb:
            raise ValueError(f"axis {axis} is not a batch axis (batch shape {self.batch_shape})")
        return ax


def _resolve(shape: int | tuple[int, ...], n: int) -> tuple[int, ...]:
    """``shape`` (int or tuple, at most one -1) as a tuple of ``n`` points."""
    s = tuple(np.atleast_1d(np.asarray(shape, int)).tolist())
    if s.count(-1) > 1:
        raise ValueError(f"shape {s}: at most one -1")
    if -1 in s:
        rest = int(np.prod([d for d in s if d != -1], dtype=int))
        if rest == 0 or n % rest:
            raise ValueError(f"cannot reshape {n} points into {s}")
        s = tuple(n // rest if d == -1 else d for d in s)
    if int(np.prod(s, dtype=int)) != n:
        raise ValueError(f"cannot reshape {n} points into {s}")
    return s
