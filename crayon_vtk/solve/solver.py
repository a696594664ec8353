"""Staged solve (paper 4.4): move existing lights, then greedily add, delete or freeze
hot-spot lights, by conjugate gradients with the paper's differences or by bounded
quasi-Newton with analytic gradients."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidOptionError, SolveError
from ..model.spotlight import SPOT_STYLES
from .objective import DOF_KINDS, PAPER_WEIGHTS, Objective, RigParameters

if TYPE_CHECKING:
    from ..model.shading import Effects, Frame
    from ..model.spotlight import Spotlight
    from .backends.base import ObjectiveBackend
    from .problem import SolveProblem

METHODS = ("fast", "paper")


@dataclass
class SolveOptions:
    """Knobs of a solve (the paper's values where it gives one).

    Every field is checked when the options are made (:func:`validate_options`): a wrong
    type (a bool is not an int), NaN, inf or a value out of range raises
    :class:`~crayon_vtk.errors.InvalidOptionError` naming the option, the value and the
    allowed range; :meth:`from_options` also refuses unknown names. The sizes are bounded
    so that memory stays bounded: ``max_new_lights`` <= 20, ``n_bins`` in [6, 20000],
    ``n_other`` and ``max_hits`` in [1, 200000], ``max_iter`` in [1, 1e7], and the sphere
    scoring's ``(max_hits + n_other) * n_bins`` cells at most 2.5e7 (64 bytes each at its
    peak: 1.6 GB).

    Parameters
    ----------
    method : {"fast", "paper"}, default: "fast"
        ``"paper"``: conjugate gradients with central differences and the paper's one-sided
        rules on the exact objective. ``"fast"``: L-BFGS-B with analytic gradients of a
        smoothed objective (smooth spot edge sharpened in steps, smoothed ``|.|``), bounds in
        place of the barrier; every stage is judged on the exact objective.
    threshold : float, default: 0.2
        T_f: success needs f below it (paper 4.4).
    compliance_floor : float, default: 0.8
        Success also needs this fraction of each pen's painted vertices to move the asked
        way by ``compliance_margin`` of the asked change (f < T_f alone can pass while a
        stroke is largely unmet).
    compliance_margin : float, default: 0.25
        Fraction of the asked change a painted vertex must achieve to count as complying.
    retain_tolerance : float, default: 0.08
        Success also needs the mean ``|c - t|`` over V_other to stay below this: the rest of
        the model keeps its look. Moving existing lights (stage 1) is kept outright only
        within half of it; otherwise it competes with new lights as a candidate.
    max_new_lights : int, default: 5
        Lights the greedy stage may add (paper 4.4).
    n_bins : int, default: 400
        Bins of the sphere of lights (paper 4.3).
    n_other : int, default: 2000
        Expected size of the V_other sample (paper 5.2).
    max_hits : int, default: 2000
        Largest V_h the objective evaluates; more hit vertices are subsampled (seeded).
    visibility : {"auto", "off", "rays"}, default: "auto"
        Bin visibility w of the sphere score: ``"rays"`` casts rays, ``"off"`` takes w = 1,
        ``"auto"`` casts rays only when shadows are simulated.
    subtractive : bool, default: True
        Dark strokes may get subtractive lights: negative-intensity spots that VTK renders as
        a local darkening, so a dark stroke need not dim the light on the rest of the model.
        False keeps the paper's additive lights only.
    spots : {"soft", "hard"}, default: "soft"
        Style of new lights: soft spots fade out before their cone edge (exponent tied to
        the cone, :func:`crayon_vtk.model.spotlight.soft_exponent`), so no edge shows on the
        model; ``"hard"`` is the paper's exponent-1 spot with VTK's hard cut-off. A light's
        style is kept through the solve.
    aim : {"hits", "center"}, default: "hits"
        Where a new light points: the hit vertices that scored its bin (with a cone just
        covering them), or the paper's sphere centre with a 10 degree cone.
    max_iter : int, default: 120
        Iterations per L-BFGS-B run (one per softness) or conjugate-gradient stage.
    tol : float, default: 1e-9
        Relative decrease of f at which L-BFGS-B stops (``"fast"``; absolute while f < 1).
        Tight on purpose: a looser test stops at the first iteration that happens to gain
        little, so where a stage ends, and every stage after it, moved with 1e-7
        perturbations of the inputs (benchmarks/results/backends.md: 15 of 108 perturbed
        solves more than 2% off at 3e-6, 1 at 1e-9).
    cg_gtol : float, default: 1e-5
        Gradient norm at which conjugate gradients stop (``"paper"``).
    softness_schedule : tuple of float, default: (0.03, 0.0)
        Widths (cosine units) of the smoothed spot edge, one L-BFGS-B run each (``"fast"``);
        the last 0 is VTK's hard cut-off.
    abs_eps : float, default: 1e-3
        Smoothing of ``|.|`` in the fast method's data terms.
    fd_step : float, default: 1e-3
        Central-difference step of the paper method.
    falloff : float, default: 0.05
        Radius of the target field's falloff around the hits, as a fraction of the
        bounding-box diagonal (paper 4.1).
    max_lights : int or None, default: None
        Merge the rig down to this many lights after the solve (paper 5.3), in [1, 100]: a
        hard limit (see :func:`merge_lights` and :func:`merge_to_max_lights`).
    prune_intensity : float, default: 0.01
        Lights the solve dims below this are removed when that does not raise f.
    stage1_dofs : tuple of str, default: all of ``DOF_KINDS``
        DOFs of the existing lights in stage 1. The paper moves only position and intensity;
        by default direction and cone move too, which darkens a stroke by re-aiming the key
        light with half the change elsewhere (measured on the pelvis: mean far-field change
        0.038 instead of 0.076). ``("position", "intensity")`` is the paper's stage 1.
    exposure_gain : float, default: 20.0
        Over-exposure penalty: a V_other vertex pushed above max(1, its current intensity)
        adds ``exposure_gain * (c - cap)`` to its retain term (VTK clamps at 1, so the shading
        there is lost). 0 is the paper's objective.
    min_gain : float, default: 5e-4
        A new light is kept only when it lowers f by at least this.
    max_deletions_in_a_row : int, default: 2
        The greedy stage stops after this many deleted lights in a row (the paper's
        "thrashing", section 7).
    """

    method: str = "fast"
    threshold: float = 0.2
    compliance_floor: float = 0.8
    compliance_margin: float = 0.25
    retain_tolerance: float = 0.08
    max_new_lights: int = 5
    n_bins: int = 400
    n_other: int = 2000
    max_hits: int = 2000
    visibility: str = "auto"
    spots: str = "soft"
    subtractive: bool = True
    aim: str = "hits"
    max_iter: int = 120
    tol: float = 1e-9
    cg_gtol: float = 1e-5
    softness_schedule: tuple[float, ...] = (0.03, 0.0)
    abs_eps: float = 1e-3
    fd_step: float = 1e-3
    falloff: float = 0.05
    max_lights: int | None = None
    prune_intensity: float = 0.01
    exposure_gain: float = 20.0
    stage1_dofs: tuple[str, ...] = DOF_KINDS
    min_gain: float = 5e-4
    max_deletions_in_a_row: int = 2

    def __post_init__(self):
        validate_options(self)

    @classmethod
    def from_options(cls, options: dict) -> SolveOptions:
        """SolveOptions from a dict of option names, refusing unknown names by name.

        Parameters
        ----------
        options : dict of str to object
            Field names and values (what ``LightDesigner.solve(**options)`` was given).

        Returns
        -------
        SolveOptions
            The checked options, the defaults where ``options`` names none.

        Raises
        ------
        InvalidOptionError
            For a name that is not a field, or a value :func:`validate_options` refuses.
        """
        unknown = sorted(set(options) - set(cls.__dataclass_fields__))
        if unknown:
            raise InvalidOptionError(
                f"unknown solve option(s) {unknown}; see SolveOptions for the names"
            )
        return cls(**options)


# -- validation of SolveOptions -----------------------------------------------------------
#: The sphere of lights is scored on (scored vertices x bins) float64 arrays, at most
#: ``max_hits + n_other`` vertices: measured 64 bytes per cell at the peak (tracemalloc of
#: LightSphere.score). Capped at 2.5e7 cells, 1.6 GB (the defaults: 1.6e6 cells, 0.1 GB).
SPHERE_CELLS_MAX = 25_000_000
#: Allowed ranges ``(low, high)`` of the integer options (bools refused). The sizes keep
#: memory bounded: the numpy pass holds about 40 float64 values per (vertex, light), so
#: 400,000 vertices (max_hits + n_other) and 5 + 20 lights stay near 3 GB, and each new light
#: (max_new_lights) or iteration (max_iter) only adds time.
INT_RANGES = {
    "max_new_lights": (0, 20),
    "n_bins": (6, 20_000),
    "n_other": (1, 200_000),
    "max_hits": (1, 200_000),
    "max_iter": (1, 10_000_000),  # iterations add time, not memory (a long viewer test: 1e6)
    "max_deletions_in_a_row": (1, 100),
}
#: Allowed ranges ``(low, high, low_open)`` of the real options (finite; bools refused).
REAL_RANGES = {
    "threshold": (0.0, 1e6, False),
    "compliance_floor": (0.0, 1.0, False),
    "compliance_margin": (0.0, 1.0, False),
    "retain_tolerance": (0.0, 1e6, True),
    "tol": (0.0, 1.0, False),
    "cg_gtol": (0.0, 1e6, False),
    "abs_eps": (0.0, 1.0, True),
    "fd_step": (0.0, 1.0, True),
    "falloff": (0.0, 1.0, False),
    "prune_intensity": (0.0, 100.0, False),
    "exposure_gain": (0.0, 1e6, False),
    "min_gain": (0.0, 1e6, False),
}
#: Allowed values of the choice options.
CHOICES = {
    "method": METHODS,
    "visibility": ("auto", "off", "rays"),
    "spots": SPOT_STYLES,
    "aim": ("hits", "center"),
}
#: max_lights: None (no merge) or an integer in this range.
MAX_LIGHTS_RANGE = (1, 100)
#: softness_schedule: 1 to this many widths, each in [0, 1] (cosine units).
MAX_SOFTNESS_RUNS = 8


def _refuse(name: str, allowed: str, value) -> InvalidOptionError:
    return InvalidOptionError(f"{name} must be {allowed}, got {value!r}")


def check_int(name: str, value, low: int, high: int) -> int:
    """``value`` as an int in [low, high]; a bool, float or string is refused by name."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise _refuse(name, f"an integer in [{low}, {high}]", value)
    if not low <= value <= high:
        raise _refuse(name, f"an integer in [{low}, {high}]", value)
    return int(value)


def check_real(name: str, value, low: float, high: float, low_open: bool = False) -> float:
    """``value`` as a finite float in [low, high] (``(low, high]`` when ``low_open``)."""
    allowed = f"a finite number in {'(' if low_open else '['}{low:g}, {high:g}]"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise _refuse(name, allowed, value)
    v = float(value)
    if not np.isfinite(v) or v > high or v < low or (low_open and v == low):
        raise _refuse(name, allowed, value)
    return v


def _check_schedule(value) -> tuple:
    name, allowed = (
        "softness_schedule",
        (f"a tuple of 1 to {MAX_SOFTNESS_RUNS} finite widths in [0, 1]"),
    )
    if not isinstance(value, (tuple, list)) or not 1 <= len(value) <= MAX_SOFTNESS_RUNS:
        raise _refuse(name, allowed, value)
    return tuple(check_real(f"{name}[{i}]", v, 0.0, 1.0) for i, v in enumerate(value))


def _check_dofs(value) -> tuple:
    allowed = f"a tuple of distinct names from {DOF_KINDS}"
    if not isinstance(value, (tuple, list)):
        raise _refuse("stage1_dofs", allowed, value)
    if any(not isinstance(k, str) or k not in DOF_KINDS for k in value) or len(set(value)) < len(
        value
    ):
        raise _refuse("stage1_dofs", allowed, value)
    return tuple(value)


def _sphere_cells(options) -> int:
    """Cells of the sphere scoring's largest array: scored vertices x bins."""
    from .light_sphere import equal_area_bins

    return (options.max_hits + options.n_other) * len(equal_area_bins(options.n_bins))


def validate_options(options) -> None:
    """Check every field of ``options`` (a :class:`SolveOptions`), normalising in place.

    Allowed values: :data:`CHOICES`, :data:`INT_RANGES`, :data:`REAL_RANGES`,
    :data:`MAX_LIGHTS_RANGE`, ``subtractive`` a bool, ``softness_schedule`` 1 to
    :data:`MAX_SOFTNESS_RUNS` widths in [0, 1], ``stage1_dofs`` distinct names of
    ``DOF_KINDS``, and ``(max_hits + n_other) * bins`` at most :data:`SPHERE_CELLS_MAX`.

    Raises
    ------
    InvalidOptionError
        Naming the option, the bad value and what is allowed.
    """
    for name, choices in CHOICES.items():
        value = getattr(options, name)
        if not isinstance(value, str) or value not in choices:
            raise _refuse(name, f"one of {choices}", value)
    for name, (low, high) in INT_RANGES.items():
        setattr(options, name, check_int(name, getattr(options, name), low, high))
    for name, (bottom, top, low_open) in REAL_RANGES.items():
        setattr(options, name, check_real(name, getattr(options, name), bottom, top, low_open))
    if not isinstance(options.subtractive, (bool, np.bool_)):
        raise _refuse("subtractive", "True or False", options.subtractive)
    options.subtractive = bool(options.subtractive)
    if options.max_lights is not None:
        low, high = MAX_LIGHTS_RANGE
        options.max_lights = check_int("max_lights", options.max_lights, low, high)
    options.softness_schedule = _check_schedule(options.softness_schedule)
    options.stage1_dofs = _check_dofs(options.stage1_dofs)
    cells = _sphere_cells(options)
    if cells > SPHERE_CELLS_MAX:
        raise InvalidOptionError(
            f"n_bins={options.n_bins} with max_hits + n_other = "
            f"{options.max_hits + options.n_other} scores {cells:,} (vertex, bin) cells, "
            f"more than {SPHERE_CELLS_MAX:,} (about 64 bytes each): lower n_bins, "
            "max_hits or n_other"
        )


@dataclass
class StageReport:
    """One optimisation stage: what moved, f before/after, cost."""

    name: str
    f_before: float
    f_after: float
    evaluations: int
    seconds: float
    accepted: bool
    note: str = ""


@dataclass
class SolveResult:
    """What a solve did.

    Parameters
    ----------
    lights : list of Spotlight
        The rig after the solve (the designer's lights if accepted).
    objective : float
        The final exact f.
    history : list of float
        Exact f after every accepted stage (first entry: the start).
    seconds : float
        Wall time of the whole solve.
    stages : list of StageReport
        Every stage run, in order, with f before and after and its cost.
    added : int
        Lights the solve added.
    removed : int
        Lights it removed (pruned or merged).
    effects : Effects
        The lighting terms simulated.
    backend : str
        The objective evaluator's name (``"numpy"``, ``"gpu"``).
    warnings : list of str
        What fell short (threshold, unmet strokes, a merge, a rejected rig), one line each.
    success : bool
        Whether the threshold and the compliance floor were reached.
    compliance : dict
        Per stroke and per pen, the fraction of painted vertices that complied.
    evaluations : int
        Objective evaluations (a gradient evaluation counts once).
    method : {"fast", "paper"}
        The optimiser the solve ran (:attr:`SolveOptions.method`).
    accepted : bool
        Whether the designer took these lights.
    """

    lights: list[Spotlight]
    objective: float
    history: list[float]
    seconds: float
    stages: list[StageReport]
    added: int
    removed: int
    effects: Effects
    backend: str
    warnings: list[str] = field(default_factory=list)
    success: bool = False
    compliance: dict = field(default_factory=dict)
    evaluations: int = 0
    method: str = "fast"
    accepted: bool = True


def paper_gradient(fun, x, f0, step):
    """Central differences with the paper's one-sided rules (section 4.4).

    Where forward and backward differences disagree in sign around a minimum (forward > 0,
    backward < 0) the component is 0; where one of them jumps (a barrier or cone
    discontinuity: one is 10x the other) the smaller one is taken.
    """
    g = np.empty_like(x)
    for i in range(len(x)):
        e = np.zeros_like(x)
        e[i] = step
        fp, fm = fun(x + e), fun(x - e)
        fwd, bwd = (fp - f0) / step, (f0 - fm) / step
        if fwd > 0 and bwd < 0:
            g[i] = 0.0
        elif abs(fwd) > 10 * abs(bwd) or abs(bwd) > 10 * abs(fwd):
            g[i] = fwd if abs(fwd) < abs(bwd) else bwd
        else:
            g[i] = (fp - fm) / (2 * step)
    return g


#: Iterations a backend's stall test looks back over (see :class:`StallStop`).
STALL_WINDOW = 3


class StallStop:
    """L-BFGS-B callback that stops a stage once ``window`` iterations together lowered f
    by less than ``window * resolution``: progress has stalled at what the backend resolves.

    A backend with a resolution (the float32 GPU pass: ``f_resolution``) needs a stop
    coarser than SolveOptions.tol, or it iterates on its own rounding. Testing one
    iteration against the resolution (scipy's ``ftol``) stops in flat, curved valleys
    where single steps gain little but many still add up: on sacrum_5k s4 the GPU's first
    stage ended at f 0.1570 where numpy's went on to 0.1546, and the harness's GPU solves
    took a median 245 evaluations against numpy's 293 (benchmarks/results/backends.md).

    Parameters
    ----------
    resolution : float, smallest decrease of f the backend resolves
    window : int, iterations looked back over
    tick : callable or None, called first after every iteration (progress; may raise)

    Examples
    --------
    >>> stop = StallStop(1e-3, window=2)
    >>> for f in (1.0, 0.9, 0.8999, 0.8998):
    ...     try:
    ...         stop.record(f)
    ...     except StopIteration:
    ...         print("stalled at", f)
    stalled at 0.8998
    """

    def __init__(self, resolution: float, window: int = STALL_WINDOW, tick=None):
        self.resolution, self.window, self.tick = resolution, window, tick
        self.history: list[float] = []

    def record(self, f: float) -> None:
        """Note one iteration's f; raises StopIteration once progress has stalled."""
        self.history.append(f)
        h, w = self.history, self.window
        if len(h) > w and h[-w - 1] - h[-1] < w * self.resolution:
            raise StopIteration

    def __call__(self, intermediate_result) -> None:
        if self.tick is not None:
            self.tick()
        self.record(float(intermediate_result.fun))


def minimize_stage(objective: Objective, options: SolveOptions, tick=None):
    """Minimise f over the enabled DOFs; returns ``(x, f_exact)`` of the best point seen.

    ``tick()`` is called after every iteration (progress reports; a cancel can raise there).
    """
    from scipy import optimize  # scipy loads on the first solve, not on import

    callback = (lambda *args: tick()) if tick is not None else None
    params = objective.params
    x0 = params.x0()
    f0 = objective(x0)
    if params.size == 0:
        return x0, f0
    best = [x0, f0]

    def consider(x, f):
        if np.isfinite(f) and f < best[1]:
            best[0], best[1] = x.copy(), f

    if options.method == "paper":

        def exact_f(x):
            f = objective(x)
            consider(x, f)
            return f

        def exact_jac(x):
            return paper_gradient(exact_f, x, exact_f(x), options.fd_step)

        optimize.minimize(
            exact_f,
            x0,
            jac=exact_jac,
            method="CG",
            callback=callback,
            options={"maxiter": options.max_iter, "gtol": options.cg_gtol},
        )
        return best[0], best[1]

    x = x0
    bounds = params.bounds()
    has_grad = getattr(objective.backend, "has_gradient", False)
    resolution = getattr(objective.backend, "f_resolution", 0.0)
    jac: bool | None  # True: fun returns (f, gradient); None: scipy differences fun
    for softness in options.softness_schedule:
        if has_grad:

            def fun(z, s=softness):
                return objective.value_and_grad(z, s, options.abs_eps)

            jac = True
        else:  # e.g. the GPU pass: forward differences of the smoothed objective

            def fun(z, s=softness):
                return objective(z, s)

            jac = None
        lbfgs = {"maxiter": options.max_iter, "ftol": options.tol, "gtol": 1e-7}
        if not has_grad:
            # scipy's default 1e-8 step changes a float32 objective by less than it resolves
            lbfgs["eps"] = getattr(objective.backend, "finite_difference_step", 1e-4)
        # no stop finer than the backend resolves (float32 keeps iterating on its rounding)
        stop = StallStop(resolution, tick=tick) if resolution > options.tol else callback
        res = optimize.minimize(
            fun, x, jac=jac, method="L-BFGS-B", bounds=bounds, options=lbfgs, callback=stop
        )
        x = np.clip(res.x, [b[0] for b in bounds], [b[1] for b in bounds])
        consider(x, objective(x))
    return best[0], best[1]


@dataclass(frozen=True)
class Candidate:
    """A rig the staged solve may end with.

    Attributes
    ----------
    lights : list of Spotlight
    dofs : list of dict, per light ``{kind: bool}``
    f : float, exact objective
    added : int, lights the greedy stage added to reach it
    success : bool, the stopping test's verdict
    path : tuple of float, f after each kept stage on the way (for the history)
    """

    lights: list
    dofs: list
    f: float
    added: int = 0
    success: bool = False
    path: tuple = ()


@dataclass
class StagedResult:
    """What :func:`staged_solve` returns.

    Attributes
    ----------
    lights : list of Spotlight, the chosen rig (merged to ``max_lights`` when set)
    dofs : list of dict
    f : float, final exact objective
    history : list of float, f at the start and after every accepted stage (a merge to
        ``max_lights`` may raise f, so its f is ``f`` but not in the history)
    stages : list of StageReport
    added, removed : int
    success : bool, threshold, compliance floor and retain tolerance all met
    compliance : dict, see :meth:`crayon_vtk.solve.problem.SolveProblem.compliance`
    warnings : list of str
    """

    lights: list
    dofs: list
    f: float
    history: list
    stages: list
    added: int
    removed: int
    success: bool
    compliance: dict
    warnings: list


class _Progress:
    """The caller's ``progress(stage, fraction)``, also called once per optimiser iteration
    with the current stage so a GUI stays live (and can cancel)."""

    def __init__(self, callback):
        self.callback = callback
        self.stage, self.fraction = "start", 0.0

    def __call__(self, stage: str, fraction: float) -> None:
        self.stage, self.fraction = stage, fraction
        if self.callback is not None:
            self.callback(stage, fraction)

    def tick(self) -> None:
        self.callback(self.stage, self.fraction)


@dataclass
class _Solve:
    """The fixed parts of one staged solve, passed to the stage functions."""

    backend: ObjectiveBackend
    frame: Frame
    problem: SolveProblem
    options: SolveOptions
    progress: _Progress
    stages: list[StageReport] = field(default_factory=list)

    def objective(self, rig, kinds, max_intensity=None) -> Objective:
        return Objective(self.backend, RigParameters(rig, self.frame, kinds, max_intensity))

    def f(self, rig) -> float:
        """Exact f of a fixed rig."""
        return self.objective(rig, [set()] * len(rig))(np.zeros(0))

    def retain_error(self, rig) -> float:
        """Mean ``|c - t|`` over V_other."""
        terms = self.objective(rig, [set()] * len(rig)).terms(np.zeros(0))
        return float(terms[1] / PAPER_WEIGHTS.retain)

    def judge(self, rig, f: float) -> tuple[dict, bool]:
        """The stopping test: f below T_f, every pen's strokes met, the rest kept."""
        report, ok = self.problem.compliance(self.backend, rig)
        opts = self.options
        return report, f < opts.threshold and ok and self.retain_error(rig) <= opts.retain_tolerance

    def minimize(self, rig, kinds, max_intensity=None):
        """Optimise ``kinds`` of ``rig``; returns (rig, f, evaluations, seconds)."""
        t, e0 = time.perf_counter(), self.backend.evaluations
        obj = self.objective(rig, kinds, max_intensity)
        tick = self.progress.tick if self.progress.callback is not None else None
        shadows = getattr(getattr(self.backend, "problem", None), "shadows", None)
        if not hasattr(shadows, "hold"):  # None, or a fixed array of factors
            shadows = None
        if shadows is not None:  # each light keeps its first map: f stays smooth to the optimiser
            shadows.hold()
        try:
            x, f = minimize_stage(obj, self.options, tick)
        finally:
            if shadows is not None:
                shadows.release()
        lights = obj.params.spotlights(x)
        if shadows is not None:  # the verdict on maps baked where the lights ended
            f = self.f(lights)
        seconds = time.perf_counter() - t
        return lights, f, self.backend.evaluations - e0, seconds


def enabled_kinds(user_dofs, stage_kinds):
    """DOF kinds a light optimises in a stage: the stage's, less those the user disabled."""
    return {k for k in stage_kinds if user_dofs.get(k, True)}


def _all_dofs() -> dict:
    return {k: True for k in DOF_KINDS}


def move_existing(run: _Solve, start: Candidate) -> tuple[Candidate, Candidate | None]:
    """Stage 1: optimise the existing lights.

    Moving the existing lights relights everything: the moved rig is kept outright only when
    the rest changes by at most half the retain tolerance; otherwise it is returned as a
    second candidate that competes with new lights.

    Returns
    -------
    (start or the moved rig, the set-aside moved rig or None)
    """
    opts = run.options
    kinds = [enabled_kinds(d, set(opts.stage1_dofs)) for d in start.dofs]
    rig, f, evals, seconds = run.minimize(start.lights, kinds)
    name = "move existing lights"
    if not f < start.f:
        run.stages.append(StageReport(name, start.f, f, evals, seconds, False))
        return start, None
    err = run.retain_error(rig)
    dofs = [dict(d) for d in start.dofs]
    if err <= opts.retain_tolerance / 2:  # success is judged by the caller
        run.stages.append(StageReport(name, start.f, f, evals, seconds, True))
        return Candidate(rig, dofs, f, 0, False, (f,)), None
    moved = Candidate(rig, dofs, f, 0, run.judge(rig, f)[1], (f,))
    note = f"set aside: changes the rest of the model (retain error {err:.3f})"
    run.stages.append(StageReport(name, start.f, f, evals, seconds, False, note))
    return start, moved


def add_lights(run: _Solve, start: Candidate, label: str) -> Candidate:
    """The greedy stage (paper 4.4): add the hot-spot light of the sphere of lights with all
    its DOFs (lights added before it: intensity only; the rig it started from: fixed, or
    dimming only without subtractive lights); delete it if f does not fall by ``min_gain``,
    else freeze it to intensity; until success, ``max_new_lights``, a sphere with no bin
    scoring, or ``max_deletions_in_a_row`` deletions (the paper's thrashing). The paper's
    hot-spot test (std/max of the scores above K = 0.4) is not used: measured on real inputs
    the ratio stays at 0.22-0.32 and falls after each pick, so it never stopped the loop
    (docs/mutation.md)."""
    opts = run.options
    run.progress(f"scoring the sphere of lights ({label})", 0.2)
    sphere = run.problem.score_sphere(run.backend, start.lights)
    rig, dofs, f = list(start.lights), list(start.dofs), start.f
    added = attempts = deleted_in_a_row = 0
    success, path = False, list(start.path)
    while added < opts.max_new_lights and attempts < opts.max_new_lights + 2:
        if sphere.exhausted:
            note = "no bin of the sphere of lights scores above 0"
            run.stages.append(StageReport(f"{label}: sphere exhausted", f, f, 0, 0.0, False, note))
            break
        b = sphere.best()
        new = sphere.initial_light(b, aim=opts.aim, spots=opts.spots)
        sphere.attenuate(b)
        attempts += 1
        run.progress(f"adding light {added + 1}", 0.2 + 0.7 * attempts / (opts.max_new_lights + 2))
        # The lights this stage started from relight the whole model: with subtractive
        # lights at hand they stay as they are, else they may only dim; the lights it added
        # keep their intensity free (paper 4.4) and do the local work.
        n_start = len(start.lights)
        fixed = [  # a light beyond the barrier still dims back to it (paper 4.2)
            i < n_start and opts.subtractive and abs(s.intensity) <= 1.0 for i, s in enumerate(rig)
        ]
        kinds = [
            enabled_kinds(d, set() if fix else {"intensity"}) for d, fix in zip(dofs, fixed)
        ] + [set(DOF_KINDS)]
        caps = [min(abs(s.intensity), 1.0) if i < n_start else 1.0 for i, s in enumerate(rig)]
        trial, f_new, evals, seconds = run.minimize(rig + [new], kinds, caps + [1.0])
        name = f"{label}: add light at bin {b}"
        if not f_new < f - opts.min_gain:
            deleted_in_a_row += 1
            note = f"deleted: f did not decrease by min_gain ({opts.min_gain})"
            thrashing = deleted_in_a_row >= opts.max_deletions_in_a_row
            if thrashing:
                note += f"; stopped after {deleted_in_a_row} deletions in a row"
            run.stages.append(StageReport(name, f, f_new, evals, seconds, False, note))
            if thrashing:
                break
            continue
        deleted_in_a_row = 0
        f_before, rig, f, dofs = f, trial, f_new, dofs + [_all_dofs()]
        path.append(f)
        added += 1
        success = run.judge(rig, f)[1]
        note = "" if success else "kept; frozen to intensity for the next stage"
        run.stages.append(StageReport(name, f_before, f, evals, seconds, True, note))
        if success:
            break
        # score the sphere again by what the rig still misses (the other pen, the rest)
        sphere = run.problem.score_sphere(run.backend, rig)
    return Candidate(rig, dofs, f, added, success, tuple(path))


def _preference(run: _Solve, candidate: Candidate):
    """Order candidate rigs: success first; then, among rigs that changed something, those
    that keep the rest of the model (within the retain tolerance, then by its error); then f.
    The unchanged start never wins by keeping the rest: it answers no stroke."""
    err = run.retain_error(candidate.lights)
    kept = bool(candidate.path) and err <= run.options.retain_tolerance
    return (not candidate.success, not kept, err if candidate.success else 0.0, candidate.f)


def prune(run: _Solve, chosen: Candidate) -> tuple[Candidate, int]:
    """Remove lights the solve switched off when that does not raise f (by 1e-6)."""
    floor = run.options.prune_intensity
    keep = [i for i, s in enumerate(chosen.lights) if abs(s.intensity) >= floor]
    if not keep or len(keep) == len(chosen.lights):
        return chosen, 0
    rig = [chosen.lights[i] for i in keep]
    f = run.f(rig)
    if not f <= chosen.f + PRUNE_TOLERANCE:
        return chosen, 0
    dofs = [chosen.dofs[i] for i in keep]
    pruned = Candidate(rig, dofs, f, chosen.added, chosen.success, chosen.path + (f,))
    return pruned, len(chosen.lights) - len(keep)


#: Rise of f that pruning a switched-off light may cause (float noise of the removed term).
PRUNE_TOLERANCE = 1e-6


def staged_solve(
    lights,
    user_dofs,
    *,
    frame,
    backend,
    problem,
    options: SolveOptions,
    progress=None,
) -> StagedResult:
    """Run the paper's stages (4.4) from ``lights``.

    Stage 1 moves the existing lights; unless that succeeds, the greedy stage adds lights
    from the sphere of lights; when moving relit the whole model and neither works alone,
    fill lights are added to the moved rig; the best candidate wins (success, then the rest
    of the model kept, then f); switched-off lights are pruned; with ``max_lights`` the rig
    is merged down (paper 5.3).

    Parameters
    ----------
    lights : list of Spotlight
    user_dofs : list of dict, per light ``{kind: bool}``; disabled kinds never move
    frame : Frame of the problem
    backend : ObjectiveBackend holding ``problem.backend_problem``
    problem : SolveProblem (:func:`crayon_vtk.solve.problem.build_problem`): sphere scoring and
        the compliance check
    options : SolveOptions
    progress : callable (stage: str, fraction: float), optional; also called after every
        optimiser iteration; an exception it raises aborts the solve

    Returns
    -------
    StagedResult
    """
    run = _Solve(backend, frame, problem, options, _Progress(progress))
    start = Candidate(list(lights), [dict(d) for d in user_dofs], run.f(list(lights)))
    run.progress("start", 0.0)
    moved = None
    current = start
    if start.lights:
        run.progress("move existing lights", 0.05)
        current, moved = move_existing(run, start)
    current = Candidate(
        current.lights,
        current.dofs,
        current.f,
        0,
        run.judge(current.lights, current.f)[1],
        current.path,
    )
    candidates = [current]
    if not current.success and options.max_new_lights > 0:
        candidates[0] = add_lights(run, current, "new lights")
    if moved is not None:
        candidates.append(moved)
        if not candidates[0].success and not moved.success and options.max_new_lights > 0:
            # Neither works alone: keep the moved lights and add fill lights to them (the
            # sphere then also scores where the rest of the model fell below its target).
            candidates.append(add_lights(run, moved, "fill lights"))
    best = min(candidates, key=lambda c: _preference(run, c))
    if best is not candidates[0]:
        run.stages.append(
            StageReport("choice", start.f, best.f, 0, 0.0, True, "kept the moved lights")
        )
    best, removed = prune(run, best)
    warnings: list[str] = []
    if options.max_lights is not None and len(best.lights) > options.max_lights:
        n_before = len(best.lights)
        best = merge_to_max_lights(run, best, warnings)
        removed += n_before - len(best.lights)
    comp, success = run.judge(best.lights, best.f)
    if best.f < options.threshold and not success:
        warnings.append(
            "f fell below the threshold but " + _unmet(comp, run.retain_error(best.lights), options)
        )
    elif not success:
        warnings.append(f"threshold not reached: f = {best.f:.4f} (T_f = {options.threshold})")
    run.progress("done", 1.0)
    return StagedResult(
        lights=best.lights,
        dofs=best.dofs,
        f=best.f,
        history=[start.f, *best.path],
        stages=run.stages,
        added=best.added,
        removed=removed,
        success=success,
        compliance=comp,
        warnings=warnings,
    )


def _unmet(compliance: dict, retain_error: float, options: SolveOptions) -> str:
    """Which part of the stopping test failed, in words (f itself passed)."""
    floor = options.compliance_floor
    short = [
        f"{pen} {compliance[pen]:.2f}"
        for pen in ("bright", "dark")
        if pen in compliance and compliance[pen] < floor
    ]
    parts = []
    if short:
        parts.append(f"strokes are not met ({', '.join(short)} complying, below {floor:g})")
    if retain_error > options.retain_tolerance:
        parts.append(
            f"the rest of the model changed (retain error {retain_error:.3f} > "
            f"{options.retain_tolerance:g})"
        )
    return " and ".join(parts) or "the stopping test failed"


def merge_to_max_lights(run: _Solve, best: Candidate, warnings: list) -> Candidate:
    """The merge stage (paper 5.3): ``best`` merged down to ``max_lights``, then refined
    with every DOF (merging alone moves the lights off the strokes they were made for).

    ``max_lights`` is a hard limit: the better of the merged and the refined rig is kept
    even when its f is above ``best``'s, and the rise is reported in ``warnings``. A rig
    with a non-finite light or one farther from the centre than :func:`light_reach` allows
    is never kept; when neither is valid the solve fails.

    Raises
    ------
    SolveError
        When no merged rig is finite and within the reach (the lights are left unchanged).
    """
    center, reach = run.problem.prepared.center, light_reach(run.problem.prepared, best.lights)
    n_before, limit = len(best.lights), run.options.max_lights
    assert limit is not None, "the merge stage runs only under a max_lights"
    merged = merge_lights(best.lights, limit, radius=run.problem.prepared.sphere_radius)
    f_merged = run.f(merged)
    refined, f_refined, evals, seconds = run.minimize(merged, [set(DOF_KINDS)] * len(merged))
    valid = [
        (f, rig)
        for f, rig in ((f_refined, refined), (f_merged, merged))
        if np.isfinite(f) and within_reach(rig, center, reach)
    ]
    if not valid:
        run.stages.append(
            StageReport("refine merged lights", f_merged, f_refined, evals, seconds, False)
        )
        raise SolveError(
            f"merging {n_before} lights into {len(merged)} (max_lights={limit}) gave no "
            f"finite rig within {reach / run.problem.prepared.diagonal:.3g} diagonals of "
            "the centre; lights unchanged"
        )
    f, rig = min(valid, key=lambda v: v[0])
    note = "" if rig is refined else "kept the merged lights: refining raised f or left reach"
    run.stages.append(
        StageReport("refine merged lights", f_merged, f_refined, evals, seconds, True, note)
    )
    warnings.append(f"merged {n_before} lights into {len(rig)} (max_lights)")
    if f > best.f + PRUNE_TOLERANCE:
        warnings.append(
            f"merging to max_lights={limit} raised f from {best.f:.4f} to {f:.4f} "
            "(max_lights is a hard limit: the best merge is kept)"
        )
    dofs = [_all_dofs() for _ in rig]
    return Candidate(rig, dofs, f, best.added, best.success, best.path)


#: Relative slack of :func:`within_reach` (rounding of a light moved on its sphere).
REACH_SLACK = 1e-6


def light_reach(prepared, lights) -> float:
    """How far from the centre a light may sit after a merge: the sphere of lights' radius,
    or the farthest of ``lights`` when one of them is farther (a user's light)."""
    dist = [np.linalg.norm(np.subtract(s.position, prepared.center)) for s in lights]
    return float(max([prepared.sphere_radius, *dist]))


def within_reach(lights, center, reach: float) -> bool:
    """Whether every light is finite and at most ``reach`` from ``center``."""
    for s in lights:
        values = np.r_[s.position, s.focal_point, s.intensity, s.cone_angle, s.exponent]
        if not np.all(np.isfinite(values)):
            return False
        if np.linalg.norm(np.subtract(s.position, center)) > reach * (1 + REACH_SLACK):
            return False
    return True


def _closest_same_sign_pair(lights, radius: float):
    """Indices (i, j) of the two lights of one sign (additive or subtractive) closest in
    ``|p_i - p_j| / radius + (1 - a_i . a_j)``, or None when no two share a sign."""
    best, pair = np.inf, None
    for i in range(len(lights)):
        for j in range(i + 1, len(lights)):
            if lights[i].is_subtractive != lights[j].is_subtractive:
                continue
            a, b = lights[i].direction, lights[j].direction
            gap = np.linalg.norm(np.subtract(lights[i].position, lights[j].position))
            d = gap / radius + (1 - a @ b)
            if d < best:
                best, pair = d, (i, j)
    return pair


def merge_pair(A, B):
    """One light in place of two of the same sign.

    Weights ``|I_A| / (|I_A| + |I_B|)`` (equal for two dark lights): the position and the
    focal distance are convex combinations, the direction the normalised weighted mean of
    the two (A's where they cancel), so the light stays between the two. The intensities
    add (clipped to the Spotlight range), the cone covers both, a soft pair stays soft.
    """
    from ..model.spotlight import MAX_INTENSITY, soft_exponent

    total = abs(A.intensity) + abs(B.intensity)
    wa = abs(A.intensity) / total if total > 0 else 0.5
    pos = wa * np.asarray(A.position, float) + (1 - wa) * np.asarray(B.position, float)
    aim = wa * A.direction + (1 - wa) * B.direction
    norm = np.linalg.norm(aim)
    aim = aim / norm if norm > 1e-9 else A.direction
    reach_a = np.linalg.norm(np.subtract(A.focal_point, A.position))
    reach_b = np.linalg.norm(np.subtract(B.focal_point, B.position))
    focal = pos + max(wa * reach_a + (1 - wa) * reach_b, 1e-9) * aim
    cone = max(A.cone_angle, B.cone_angle)
    return A.replace(
        position=pos,
        focal_point=focal,
        intensity=float(np.clip(A.intensity + B.intensity, -MAX_INTENSITY, MAX_INTENSITY)),
        cone_angle=cone,
        # a soft pair stays soft: the exponent follows the merged cone
        exponent=soft_exponent(cone) if A.is_soft or B.is_soft else A.exponent,
    )


def merge_lights(lights, max_lights: int, *, radius: float):
    """Cluster lights down to ``max_lights`` (paper 5.3).

    Repeatedly merges the two lights of one sign closest in ``|p_i - p_j| / radius +
    (1 - a_i . a_j)`` (position distance relative to the sphere of lights' radius plus the
    angle between their directions: both dimensionless, so the same lights merge at any
    scale or offset) by :func:`merge_pair`: the merged light lies between them.

    Lights of opposite signs are never merged: an additive and a subtractive light cancel
    in one (their intensities sum to about 0, and an intensity-weighted position then lies
    far outside both). When only lights of different signs are left above ``max_lights``,
    the weakest (smallest ``|intensity|``) is removed instead.

    Parameters
    ----------
    lights : list of Spotlight
    max_lights : int, >= 1
    radius : float, radius of the sphere of lights (the bounding-box diagonal)

    Returns
    -------
    list of Spotlight, ``min(len(lights), max(1, max_lights))`` of them

    Examples
    --------
    >>> from crayon_vtk import Spotlight
    >>> from crayon_vtk.solve.solver import merge_lights
    >>> rig = [Spotlight(position=(0, 0, 5), intensity=0.3),
    ...        Spotlight(position=(0, 0.1, 5), intensity=0.2),
    ...        Spotlight(position=(5, 0, 0), intensity=0.4)]
    >>> [round(s.intensity, 2) for s in merge_lights(rig, 2, radius=5.0)]
    [0.4, 0.5]
    >>> dark = rig[0].replace(intensity=-0.3)  # opposite signs: the weaker is removed
    >>> [round(s.intensity, 2) for s in merge_lights([rig[2], dark], 1, radius=5.0)]
    [0.4]
    """
    lights = list(lights)
    while len(lights) > max(1, max_lights):
        pair = _closest_same_sign_pair(lights, radius)
        if pair is None:
            # the weakest goes; of two equally strong, the subtractive one (the key light stays)
            weakest = min(
                range(len(lights)),
                key=lambda k: (abs(lights[k].intensity), not lights[k].is_subtractive),
            )
            del lights[weakest]
            continue
        merged = merge_pair(lights[pair[0]], lights[pair[1]])
        lights = [s for k, s in enumerate(lights) if k not in pair] + [merged]
    return lights
