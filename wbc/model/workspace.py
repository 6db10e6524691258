"""Pinocchio ``Data`` as a workspace: rebuilt from its model, never pickled or copied.

A ``pinocchio.Data`` restored by pickle (and so by ``copy.deepcopy``) is not safe to use:
with pin 4.1.0, ``pinocchio.cholesky.decompose`` on an unpickled ``Data`` crashes the process
(a segmentation fault; reproduced on ``pin.buildSampleModelHumanoid()``). Every object of
``wbc`` that keeps a ``Data`` only uses it as scratch space that each call fills again from
(q, v), so its copies get a fresh ``model.createData()`` instead.
"""

from __future__ import annotations

from typing import Any

import pinocchio as pin

_FIELDS = "_pinocchio_data_fields"


class PinocchioWorkspace:
    """Mixin: the ``pinocchio.Data`` attributes are rebuilt on unpickling and deep copies.

    The model is ``self.model`` when the object has one, else ``self.robot.model``
    (override :meth:`_workspace_model` otherwise). Subclasses that define their own
    ``__getstate__`` / ``__setstate__`` call these first.
    """

    def __getstate__(self) -> dict[str, Any]:
        """The instance's attributes with every ``pinocchio.Data`` replaced by None."""
        state = self.__dict__.copy()
        fields = tuple(name for name, value in state.items() if isinstance(value, pin.Data))
        for name in fields:
            state[name] = None
        state[_FIELDS] = fields
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore the attributes and give each ``Data`` attribute a fresh one."""
        state = dict(state)
        fields = state.pop(_FIELDS, ())
        self.__dict__.update(state)
        if fields:
            model = self._workspace_model()
            for name in fields:
                setattr(self, name, model.createData())

    def _workspace_model(self) -> pin.Model:
        model = getattr(self, "model", None)
        if isinstance(model, pin.Model):
            return model
        robot_model: pin.Model = self.robot.model  # type: ignore[attr-defined]
        return robot_model
