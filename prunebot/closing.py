"""`Closing`: the `with` protocol for objects that hold a resource freed by `close()`."""

from __future__ import annotations

from types import TracebackType
from typing import Self


class Closing:
    """Base of classes with a `close()` method: `with obj:` closes it on exit."""

    def close(self) -> None:
        """Free what the object holds."""
        raise NotImplementedError

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
