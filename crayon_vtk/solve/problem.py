"""One solve's problem (paper 4.1-4.3, 5.2): from the prepared mesh, the current lighting and
one input's strokes to what the staged solver works on.

:func:`build_problem` turns (prepared mesh, strokes, options, rng) into a :class:`SolveProblem`:
the target field, V_h and the V_other sample with the paper's weights folded in (the
backend's :class:`~crayon_vtk.solve.backends.base.Problem`), the scoring of the sphere of lights for
new lights, and the stopping test's compliance check. The session object only keeps state.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import SolveError
from ..model.appearance import Appearance
from ..model.shading import Effects, Frame, LightArrays
from ..model.strokes import MAX_STRENGTH
from .backends.base import Problem
from .light_sphere import LightSphere
from .objective import PAPER_WEIGHTS
from .sampling import srn_sample
from .target import TargetField, build_target

if TYPE_CHECKING:  # the solver and the mesh import this module's neighbours
    from ..model.mesh import PreparedMesh
    from .solver import SolveOptions

#: Hit vertices whose bin visibility is ray cast (32 x 400 bins cost 0.13 s on the pelvis).
VISIBILITY_SAMPLE = 32
#: A V_other vertex this far below its target under a moved rig scores the sphere of lights
#: as an implicit bright stroke (fill lights relight what moving the key light darkened).
DEFICIT_FLOOR = 0.05
#: Deficit at which such a vertex weighs as much as one hit vertex's share ...
DEFICIT_FULL = 0.2
#: ... capped at this many shares ...
DEFICIT_CAP = 1.5
#: ... and the deficits together weigh this many times the hit vertices' share.
DEFICIT_GAIN = 3.0


def pen_balance(signs) -> np.ndarray:
    """(h,) weights of mean 1 that give each pen used the same total weight.

    f_change is a mean over V_h (paper 4.2): with 7,000 dark and 260 bright hit vertices
    the bright strokes would weigh 4% of it, and a light for them could not lower f by
    ``min_gain``. Each pen counts equally instead; with one pen this is all ones.

    Examples
    --------
    >>> from crayon_vtk.solve.problem import pen_balance
    >>> pen_balance([1, 1, 1, -1]).tolist()
    [0.6666666666666666, 0.6666666666666666, 0.6666666666666666, 2.0]
    """
    signs = np.asarray(signs, float)
    out = np.ones(len(signs))
    pens = [signs > 0, signs < 0]
    used = [p for p in pens if p.any()]
    for p in used:
        out[p] = len(signs) / (len(used) * p.sum())
    return out


@dataclass
class SolveProblem:
    """Everything one solve works on, in the designer's normalised :class:`Frame`.

    Attributes
    ----------
    prepared : PreparedMesh
    frame : Frame
    strokes : list of Stroke, the input
    field : TargetField, target of every vertex
    current : (n,) float, the intensities before the solve
    hit_ids, hit_sign, requested : (h,) int, (h,) float, (h,) float: V_h as the objective sees
        it (a seeded subsample of at most ``max_hits`` of ``field.hit_ids``), its pen signs
        and the signed change the target asks of it
    other_ids : (k,) int, the V_other sample plus earlier inputs' hit vertices
    backend_problem : Problem, rows ``[hit_ids, other_ids]`` with the paper's weights
    rng : numpy.random.Generator, the solve's seeded generator (sphere visibility sample)
    """

    prepared: PreparedMesh
    frame: Frame
    strokes: list
    field: TargetField
    current: np.ndarray
    hit_ids: np.ndarray
    hit_sign: np.ndarray
    requested: np.ndarray
    other_ids: np.ndarray
    backend_problem: Problem
    options: SolveOptions
    rng: np.random.Generator
    # dataclasses.field by its module: the attribute ``field`` shadows the name here
    warnings: list = dataclasses.field(default_factory=list)
    _visibility: tuple | None = dataclasses.field(default=None, repr=False)

    @property
    def n_hits(self) -> int:
        return len(self.hit_ids)

    def score_sphere(self, backend, rig) -> LightSphere:
        """Bins scored by the hit vertices, each by the share of its asked change ``rig``
        still misses, and, where ``rig`` leaves parts of V_other below their target (a
        moved key light), by those deficits as implicit bright strokes.

        Parameters
        ----------
        backend : ObjectiveBackend holding :attr:`backend_problem`
        rig : list of Spotlight, the rig new lights join
        """
        pm, opts = self.prepared, self.options
        sel, vis = self._bin_visibility()
        ids, signs = self.hit_ids[sel], self.hit_sign[sel]
        c = np.minimum(backend.intensities(LightArrays.from_spotlights(rig, self.frame)), 1.0)
        # a hit vertex weighs by the share of its asked change that ``rig`` still misses: once
        # a light met one pen, the sphere is scored by what is left (the other pen)
        missing = self.hit_sign * (self.backend_problem.targets[: self.n_hits] - c[: self.n_hits])
        asked = np.abs(self.requested)
        remaining = np.where(asked > 1e-9, np.clip(missing / np.maximum(asked, 1e-9), 0, 1), 0)
        weights = pen_balance(signs) * remaining[sel]
        deficit = (self.backend_problem.targets - c)[self.n_hits :]
        low = np.flatnonzero(deficit > DEFICIT_FLOOR)
        if len(low):
            share = len(sel) / max(len(self.other_ids), 1)
            ids = np.concatenate([ids, self.other_ids[low]])
            signs = np.concatenate([signs, np.ones(len(low))])
            extra = np.minimum(deficit[low] / DEFICIT_FULL, DEFICIT_CAP) * share * DEFICIT_GAIN
            weights = np.concatenate([weights, extra])
            if vis is not None:
                vis = np.vstack([vis, np.ones((len(low), vis.shape[1]))])
        return LightSphere.score(
            pm.center,
            pm.sphere_radius,
            pm.points[ids],
            pm.normals[ids],
            signs,
            n_bins=opts.n_bins,
            visibility=vis,
            weights=weights,
            subtractive=opts.subtractive,
        )

    def _bin_visibility(self):
        """Hit rows the sphere is scored by and their (s, bins) ray-cast visibility (None
        without rays). Cast once per solve: it does not depend on the rig, and the greedy
        stage scores the sphere again after each light it keeps."""
        if self._visibility is None:
            opts = self.options
            sel, vis = np.arange(self.n_hits), None
            if opts.visibility == "rays" or (
                opts.visibility == "auto" and self.backend_problem.effects.shadows
            ):
                from .visibility import bin_visibility

                size = min(self.n_hits, VISIBILITY_SAMPLE)
                sel = np.sort(self.rng.choice(self.n_hits, size=size, replace=False))
                vis = bin_visibility(self.prepared, self.hit_ids[sel], opts.n_bins)
            self._visibility = (sel, vis)
        return self._visibility

    def compliance(self, backend, rig) -> tuple[dict, bool]:
        """Fraction of each stroke's (and pen's) hit vertices that moved as asked.

        A vertex complies when it moved the asked way by ``compliance_margin`` of the asked
        change (or, where almost nothing was asked, did not move the wrong way by 0.01).
        Evaluated by the solve's own backend on V_h, so f and the stopping test see the same
        model.

        Returns
        -------
        report : dict, ``"stroke k (pen)"`` and ``"bright"``/``"dark"`` -> fraction in [0, 1]
        ok : bool, every pen at or above ``compliance_floor``
        """
        opts = self.options
        arrays = LightArrays.from_spotlights(rig, self.frame)
        c = np.clip(backend.intensities(arrays)[: self.n_hits], 0.0, 1.0)
        moved = self.hit_sign * (c - self.current[self.hit_ids])
        asked = np.abs(self.requested)
        good = np.where(asked > 0.01, moved >= opts.compliance_margin * asked, moved >= -0.01)
        row = np.full(self.prepared.n_points, -1)
        row[self.hit_ids] = np.arange(self.n_hits)
        report = {}
        for k, s in enumerate(self.strokes):
            rows = row[s.ids]
            rows = rows[rows >= 0]
            report[f"stroke {k} ({s.pen})"] = float(np.mean(good[rows])) if len(rows) else np.nan
        ok = True
        for pen, sign in (("bright", 1.0), ("dark", -1.0)):
            sel = self.hit_sign == sign
            if sel.any():
                report[pen] = float(np.mean(good[sel]))
                ok &= report[pen] >= opts.compliance_floor
        return report, bool(ok)


def build_problem(
    prepared,
    frame: Frame,
    *,
    strokes,
    current,
    material,
    eye,
    effects: Effects,
    options,
    rng: np.random.Generator,
    past_hits=None,
) -> SolveProblem:
    """The problem of one solve.

    Parameters
    ----------
    prepared : PreparedMesh
    frame : Frame, the normalised coordinates of the numerics
    strokes : list of Stroke, the input
    current : (n,) float, every vertex's intensity under the current rig
    material : Material or Appearance (per vertex of ``prepared``, fixed lights included)
    eye : (3,) float, world position of the eye (specular term)
    effects : Effects, the terms the solve simulates
    options : SolveOptions
    rng : numpy.random.Generator, seeded; drives the V_other and V_h samples
    past_hits : (p,) int, optional, vertices earlier inputs painted: kept in V_other so
        their results are retained

    Returns
    -------
    SolveProblem

    Raises
    ------
    SolveError
        When every painted vertex is painted both bright and dark.

    Examples
    --------
    >>> import numpy as np, pyvista as pv
    >>> import crayon_vtk as cv
    >>> from crayon_vtk.solve.problem import build_problem
    >>> d = cv.LightDesigner(pv.Sphere())
    >>> _ = d.paint(range(10), pen="bright")
    >>> sp = build_problem(d.prepared, d.frame, strokes=d.pending_strokes,
    ...                    current=d.intensities(), material=d.material, eye=d.eye,
    ...                    effects=d.effects(), options=cv.SolveOptions(),
    ...                    rng=np.random.default_rng(0))
    >>> sp.n_hits, bool(sp.backend_problem.weights[:10].sum().round(6) == 0.7)
    (10, True)
    """
    pm = prepared
    albedo = material.albedo if isinstance(material, Appearance) else None
    field_ = build_target(
        current, strokes, pm, falloff=options.falloff, max_strength=MAX_STRENGTH, albedo=albedo
    )
    warnings = []
    if len(field_.conflicts):
        warnings.append(
            f"{len(field_.conflicts)} vertices painted both bright and dark: "
            "left unchanged, not averaged"
        )
    if field_.adjacent_conflicts:
        warnings.append(
            f"bright and dark strokes touch along {field_.adjacent_conflicts} edges: "
            "conflicting input"
        )
    hits = field_.hit_ids
    if len(hits) == 0:
        raise SolveError(
            "every painted vertex is painted both bright and dark: no consistent target"
        )
    past = np.zeros(0, int) if past_hits is None else np.asarray(past_hits, int)
    sample = srn_sample(pm.points - pm.center, hits, pm.edges, options.n_other, rng, exclude=past)
    other = np.concatenate([sample, np.setdiff1d(past, hits)]).astype(int)
    # f_change is a mean over V_h: a seeded subsample estimates it at a cost that does not
    # grow with the mesh's resolution.
    pick = np.arange(len(hits))
    if len(hits) > options.max_hits:
        pick = np.sort(rng.choice(len(hits), size=options.max_hits, replace=False))
    hit_ids, hit_sign = hits[pick], field_.hit_sign[pick]
    ids = np.concatenate([hit_ids, other])
    weights = np.concatenate(
        [
            PAPER_WEIGHTS.change * pen_balance(hit_sign) / len(hit_ids),
            np.full(len(other), PAPER_WEIGHTS.retain / max(len(other), 1)),
        ]
    )
    groups = np.concatenate([np.zeros(len(hit_ids), int), np.ones(len(other), int)])
    # Over-exposure outside the strokes: VTK clamps each channel at 1, so pushing a vertex of
    # V_other past max(clip, its current intensity) loses its shading; it costs
    # exposure_gain times more. clip is 1 on a white surface, less on a coloured one.
    gain = np.concatenate([np.zeros(len(hit_ids)), np.full(len(other), options.exposure_gain)])
    clip = material.take(ids).clip_luminance() if isinstance(material, Appearance) else 1.0
    cap = np.maximum(clip, np.asarray(current, float)[ids])
    backend_problem = Problem(
        frame.to_local(pm.points[ids]),
        pm.normals[ids],
        field_.target[ids],
        weights,
        groups,
        material.take(ids) if isinstance(material, Appearance) else material,
        frame.to_local(eye),
        effects,
        exposure_gain=gain if options.exposure_gain > 0 else None,
        exposure_cap=cap,
    )
    return SolveProblem(
        prepared=pm,
        frame=frame,
        strokes=list(strokes),
        field=field_,
        current=np.asarray(current, float),
        hit_ids=hit_ids,
        hit_sign=hit_sign,
        requested=field_.requested[pick],
        other_ids=other,
        backend_problem=backend_problem,
        options=options,
        rng=rng,
        warnings=warnings,
    )
