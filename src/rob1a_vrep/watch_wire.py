"""How the values of a ``rob1a.fetch`` watch set travel: numbers packed, the rest as they are.

A legacy program streams the same reads every tick (16 proximity sensors and a position on
the P3-DX), and their values go back with every step. cbor2 (6.3 here) costs about a
microsecond per nested container and more than half a microsecond per negative integer:
134 us for those 17 values as nested CBOR. So each read whose value is a fixed set of
numbers travels as its numbers, all the watch set's in one packed array of doubles (one
CBOR byte string, a few microseconds), and the client rebuilds the value; any other read's
value, and a failed read's error text, goes in a plain list beside it.
"""

from __future__ import annotations

from array import array
from typing import Any, Callable, Sequence

__all__ = ["LOCAL_CALLS_KEY", "WatchLayout", "WatchSet"]

LOCAL_CALLS_KEY = "rob1aLocalCalls"
"""A field the program's process adds to an official client's request it sends on: how many
of that client's reads it answered itself since (rob1a_vrep.req_wire), which the server
counts in its poll budget as if it had answered them."""


def _proximity(v: Any) -> tuple[float, ...]:
    point, normal = v[2], v[4]
    return (v[0], v[1], point[0], point[1], point[2], v[3], normal[0], normal[1], normal[2])


def _proximity_back(f: list[float], i: int) -> tuple[Any, ...]:
    return (int(f[i]), f[i + 1], f[i + 2:i + 5], int(f[i + 5]), f[i + 6:i + 9])


def _triple_back(f: list[float], i: int) -> list[float]:
    return f[i:i + 3]


_PACKED: dict[str, tuple[Callable[[Any], Sequence[float]], int, Callable[[list[float], int], Any]]] = {
    "readProximitySensor": (_proximity, 9, _proximity_back),
    "getObjectPosition": (tuple, 3, _triple_back),
    "getObjectOrientation": (tuple, 3, _triple_back),
}
"""Function -> (its value as numbers, how many, the value rebuilt from them). Every number
of these values is a double or a small whole number (a state, a handle), exact as a double."""


def _shape(name: str):
    return _PACKED.get(name[4:] if name.startswith("sim.") else name)


_ERRORS = (Exception,)


class WatchSet:
    """The server's side: a set of reads, each a function of the server with its arguments,
    answered together as (packed doubles, the other values in order, indices of the reads
    that failed). ``errors``: the exceptions that make a read fail (its text is its value).

    ``readers`` (optional, one per read or None): a function of ``snapshot()`` (taken once
    per answer: the tick's readings, say) that gives a packed read's numbers directly, the
    same numbers as packing ``fn(*args)``, looked up once when the set is made (e.g.
    :meth:`rob1a_vrep.objects.ObjectModel.proximity_reader`). Without ``snapshot`` they are
    given None."""

    def __init__(self, reads: Sequence[tuple[str, Callable[..., Any], Sequence[Any]]],
                 errors: tuple[type[BaseException], ...] = _ERRORS,
                 readers: Sequence[Callable[[Any], Sequence[float]] | None] | None = None,
                 snapshot: Callable[[], Any] | None = None) -> None:
        self.names = [name for name, _, _ in reads]
        self._reads = [(fn, list(args), (_shape(name) or (None,))[0]) for name, fn, args in reads]
        self._readers = list(readers) if readers is not None else [None] * len(self._reads)
        if len(self._readers) != len(self._reads):
            raise ValueError(f"{len(self._readers)} readers for {len(self._reads)} reads")
        self._errors = errors
        self._snapshot = snapshot if any(r is not None for r in self._readers) else None
        self._all_read = all(r is not None for r in self._readers)   # a legacy tick's usual set

    def answer(self) -> tuple[bytes, list[Any], list[int]]:
        numbers: list[float] = []
        others: list[Any] = []
        failed: list[int] = []
        readers = self._readers
        snapshot = self._snapshot() if self._snapshot is not None else None
        if self._all_read:
            extend = numbers.extend
            for reader in readers:
                extend(reader(snapshot))  # type: ignore[misc]
            return array("d", numbers).tobytes(), others, failed
        for k, (fn, args, pack) in enumerate(self._reads):
            reader = readers[k]
            if reader is not None:
                numbers.extend(reader(snapshot))
                continue
            try:
                value = fn(*args)
            except self._errors as exc:
                others.append(str(exc))
                failed.append(k)
                continue
            if pack is None:
                others.append(value)
            else:
                numbers.extend(pack(value))
        return array("d", numbers).tobytes(), others, failed


class WatchLayout:
    """The client's side: where each read's value is in a :class:`WatchSet`'s answer."""

    def __init__(self, names: Sequence[str]) -> None:
        self._shapes = [(shape[1], shape[2]) if shape is not None else None for shape in map(_shape, names)]
        # Every read packed and none failed (a legacy tick's usual answer): where each starts.
        self._plan: list[tuple[Callable[[list[float], int], Any], int]] | None = None
        if all(shape is not None for shape in self._shapes):
            at, self._plan = 0, []
            for count, back in self._shapes:  # type: ignore[misc]
                self._plan.append((back, at))
                at += count

    @property
    def places(self) -> list[tuple[Callable[[list[float], int], Any], int]] | None:
        """When every read is packed: each read's (rebuild, start) in :meth:`numbers` of an
        answer where none failed; ``rebuild(numbers, start)`` is its value. None otherwise."""
        return self._plan

    @staticmethod
    def numbers(packed: bytes) -> list[float]:
        """An answer's packed doubles as a list (one list, then slices: cheaper than indexing the array)."""
        return array("d", packed).tolist()

    def rebuild(self, packed: bytes, others: Sequence[Any], failed: Sequence[int]) -> list[Any]:
        """The values, in the reads' order, as the functions return them (a failed read's: its error text)."""
        numbers = self.numbers(packed)
        if self._plan is not None and not failed:
            return [back(numbers, at) for back, at in self._plan]
        values: list[Any] = []
        bad = set(failed) if failed else ()
        i = j = 0
        for k, shape in enumerate(self._shapes):
            if shape is None or k in bad:
                values.append(others[j])
                j += 1
            else:
                values.append(shape[1](numbers, i))
                i += shape[0]
        return values
