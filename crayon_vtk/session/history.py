"""The undo history of a design session: one :class:`DesignState` per input, a cursor into
them for undo and redo, and the last input that :meth:`LightDesigner.repeat_last` repeats."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np


@dataclass(frozen=True)
class DesignState:
    """One point of the undo history: the rig, its per-light DOF switches, the input that
    produced it (for repeat_last) and the vertices all inputs so far painted (kept in V_other
    so their results are retained; undo forgets an undone input's)."""

    lights: tuple
    dofs: tuple
    input: tuple = ()
    past_hits: np.ndarray = field(default_factory=lambda: np.zeros(0, int), compare=False)


class DesignHistory:
    """The states of a session, oldest first, and the one it is at.

    Parameters
    ----------
    first : DesignState
        The starting rig (no input).

    Examples
    --------
    >>> h = DesignHistory(DesignState(lights=(), dofs=()))
    >>> h.push(DesignState(lights=("a",), dofs=({},), input=("stroke",)))
    >>> h.can_undo, h.undo().lights, h.can_redo, h.last_input()
    (True, (), True, ())
    """

    def __init__(self, first: DesignState):
        self.states = [first]
        self.cursor = 0

    def __copy__(self) -> DesignHistory:
        # a solve's working copy pushes onto its own list, never onto the session's
        other = DesignHistory(self.states[0])
        other.states, other.cursor = list(self.states), self.cursor
        return other

    @property
    def can_undo(self) -> bool:
        return self.cursor > 0

    @property
    def can_redo(self) -> bool:
        return self.cursor < len(self.states) - 1

    def push(self, state: DesignState) -> None:
        """Make ``state`` the current one; the states undone before it are forgotten."""
        del self.states[self.cursor + 1 :]
        self.states.append(state)
        self.cursor = len(self.states) - 1

    def undo(self) -> DesignState | None:
        """Step back; the state to restore, or None when there is no earlier one."""
        if not self.can_undo:
            return None
        self.cursor -= 1
        return self.states[self.cursor]

    def redo(self) -> DesignState | None:
        """Step forward again; the state to restore, or None when none was undone."""
        if not self.can_redo:
            return None
        self.cursor += 1
        return self.states[self.cursor]

    def last_input(self) -> tuple:
        """The strokes of the latest input up to the current state (empty: none)."""
        return next((s.input for s in reversed(self.states[: self.cursor + 1]) if s.input), ())

    def forget_inputs(self) -> None:
        """Drop every state's input and painted vertices (they name vertices that are gone)."""
        self.states = [replace(s, input=(), past_hits=np.zeros(0, int)) for s in self.states]
