"""Named slices of a flat observation vector: the one place that says what each index means."""

from __future__ import annotations

from collections.abc import Iterable, Iterator


class ObservationLayout:
    """An ordered list of named, contiguous blocks of a flat observation.

    :param blocks: ``(name, size)`` pairs in order.
    """

    def __init__(self, blocks: Iterable[tuple[str, int]]):
        self._slices: dict[str, slice] = {}
        start = 0
        for name, size in blocks:
            if name in self._slices:
                raise ValueError(f"observation block {name!r} appears twice")
            self._slices[name] = slice(start, start + int(size))
            start += int(size)
        self.size = start

    def __getitem__(self, name: str) -> slice:
        try:
            return self._slices[name]
        except KeyError:
            raise KeyError(
                f"no observation block {name!r}; blocks are {list(self._slices)}"
            ) from None

    def __contains__(self, name: str) -> bool:
        return name in self._slices

    def __iter__(self) -> Iterator[tuple[str, slice]]:
        return iter(self._slices.items())

    def extended(self, blocks: Iterable[tuple[str, int]]) -> ObservationLayout:
        """A layout with ``blocks`` appended after this one's."""
        return ObservationLayout(
            [*((n, s.stop - s.start) for n, s in self._slices.items()), *blocks]
        )

    def describe(self) -> str:
        """One line per block: ``start:stop name``."""
        return "\n".join(f"{s.start:3d}:{s.stop:<3d} {n}" for n, s in self._slices.items())

    def __repr__(self) -> str:
        inner = ", ".join(f"{n}={s.start}:{s.stop}" for n, s in self._slices.items())
        return f"ObservationLayout({inner})"
