"""A controller that wraps another: its status and backend are the wrapped one's."""

from __future__ import annotations

from typing import Any


class ControllerWrapper:
    """Mixin for controllers that wrap ``self.controller`` (observers, safety, elastic joints).

    Subclasses whose tick makes a status of its own override :attr:`status`.
    """

    controller: Any

    @property
    def status(self) -> Any:
        """The wrapped controller's status of the last tick."""
        return self.controller.status

    @property
    def backend(self) -> str:
        """The wrapped controller's backend (``"python"`` when it has none)."""
        return str(getattr(self.controller, "backend", "python"))
