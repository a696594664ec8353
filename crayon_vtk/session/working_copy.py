"""A solve's working copy of a design session, committed only to an unchanged session.

The Qt viewer solves on a worker thread while the window stays live. The solve runs on a
:class:`SolveTicket`'s working copy, so nothing the user does meanwhile can change the session
under it, and the result is committed on the GUI thread only when the session is unchanged
(a result computed on a mesh that is no longer the designer's would name vertices that are
gone). It reads the designer's own attributes and those of its parts, so it lives beside
the designer.
"""

from __future__ import annotations

import copy

#: Session attributes (the designer's, or its parts') that only cache (a solve fills them):
#: they may differ between the session and the solve's working copy without the session
#: having changed.
_CACHES = frozenset({"maps", "backend_obj", "backend_size", "last_result"})
#: What a changed attribute means to the user, for the refusal message.
_WHAT_CHANGED = {
    "prepared": "the mesh",
    "_lights": "the lights",
    "pending_strokes": "the strokes",
    "_dofs": "the DOF switches",
    "material": "the material",
    "setting": "the shadows",
    "states": "the history",
    "cursor": "the history",
    "_past_hits": "the history",
}


def _holders(designer) -> dict:
    """Which object holds each attribute of the session: the designer, or the part it holds
    (``LightDesigner._PARTS``); the parts' attribute names differ from the designer's."""
    holders = {}
    for key, value in vars(designer).items():
        if key in designer._PARTS:
            holders.update(dict.fromkeys(vars(value), value))
        else:
            holders[key] = designer
    return holders


def _state(designer) -> dict:
    """The session's attributes by name, the parts' included, as the objects they are now."""
    return {key: vars(holder)[key] for key, holder in _holders(designer).items()}


class SolveTicket:
    """One solve's working copy of a :class:`LightDesigner`, committed on the plotter's thread.

    The solve runs on :attr:`work`, a shallow copy of the session that shares its mesh,
    scene and backend but owns the containers a solve edits (lights, DOF switches, history,
    strokes), so the session itself is never touched while it runs. :meth:`commit` makes the
    session the working copy's state, and is refused (:meth:`changes`) when the session
    changed meanwhile: a result computed on a mesh that is no longer the designer's would
    point at vertices that are gone.

    Parameters
    ----------
    designer : LightDesigner
        The session.
    """

    def __init__(self, designer):
        self.designer = designer
        self._begin = _state(designer)  # the attribute objects as the solve found them
        self._dofs = [dict(d) for d in designer._dofs]
        self._strokes = list(designer.pending_strokes)
        work = copy.copy(designer)
        for part in designer._PARTS:  # its own parts: what the solve sets stays in the copy
            setattr(work, part, copy.copy(getattr(designer, part)))
        work._dofs = [dict(d) for d in designer._dofs]
        work.pending_strokes = list(designer.pending_strokes)
        self.work = work

    def changes(self, designer) -> list[str]:
        """What of ``designer`` changed since the solve began, in words (empty: nothing).

        ``["the mesh"]`` when its mesh changed (its scene, strokes and history follow);
        ``["the designer"]`` when ``designer`` is another session.
        """
        if designer is not self.designer:
            return ["the designer"]
        now, begin = _state(designer), self._begin
        names = {
            k for k in set(now) | set(begin) if k not in _CACHES and now.get(k) is not begin.get(k)
        }
        if designer._dofs != self._dofs:
            names.add("_dofs")
        strokes = designer.pending_strokes
        if len(strokes) != len(self._strokes) or any(
            a is not b for a, b in zip(strokes, self._strokes)
        ):
            names.add("pending_strokes")
        labels = {_WHAT_CHANGED.get(k, "the session") for k in names}
        return ["the mesh"] if "the mesh" in labels else sorted(labels)  # the rest follows

    def commit(self) -> None:
        """Make the session the working copy's state (its solve's result)."""
        vars(self.designer).update(vars(self.work))

    def keep_caches(self) -> None:
        """After a failed solve: keep what the working copy cached (its backend), nothing else."""
        holders, begin, work = _holders(self.designer), self._begin, _state(self.work)
        for key in _CACHES - {"last_result"}:
            if key in work and key in holders and vars(holders[key])[key] is begin.get(key):
                vars(holders[key])[key] = work[key]

    def discard(self) -> None:
        """Drop the working copy; close a backend it made that the session does not hold."""
        made = _state(self.work).get("backend_obj")
        held = (_state(self.designer).get("backend_obj"), self._begin.get("backend_obj"))
        if made is not None and all(made is not h for h in held):
            self.work.close()
