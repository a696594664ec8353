"""Staged solve (paper 4.4): move existing lights, then greedily add, delete or freeze
hot-spot lights, by conjugate gradients with the paper's differences or by bounded
quasi-Newton with analytic gradients."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from .objective import DOF_KINDS, Objective, RigParameters

METHODS = ("fast", "paper")


@dataclass
class SolveOptions:
    """Knobs of a solve (defaults are the paper's where it gives one).

    Attributes
    ----------
    method : {"fast", "paper"}
        ``"paper"``: conjugate gradients with central differences and the paper's one-sided
        rules on the exact objective. ``"fast"``: L-BFGS-B with analytic gradients of a
        smoothed objective (smooth spot edge sharpened in steps, smoothed |.|), bounds in
        place of the barrier; every stage is judged on the exact objective.
    threshold : float
        T_f, success when f falls below it (0.2).
    compliance_floor : float
        Success also needs this fraction of each pen's painted vertices to move the asked
        way by ``compliance_margin`` of the asked change (f < T_f alone can pass while a
        stroke is largely unmet).
    stage1_dofs : tuple of str
        DOFs of the existing lights in stage 1. The paper moves only position and intensity;
        by default direction and cone move too, which darkens a stroke by re-aiming the key
        light with half the change elsewhere (measured on the pelvis: mean far-field change
        0.038 instead of 0.076). ``("position", "intensity")`` is the paper's stage 1.
    tol : float
        Relative decrease of f at which L-BFGS-B stops (``"fast"``).
    cg_gtol : float
        Gradient norm at which conjugate gradients stop (``"paper"``).
    retain_tolerance : float
        Success also needs the mean |c - t| over V_other to stay below this: the rest of
        the model keeps its look. Moving existing lights (stage 1) is kept outright only
        within half of it; otherwise it competes with new lights as a candidate.
    """

    method: str = "fast"
    threshold: float = 0.2
    compliance_floor: float = 0.8
    compliance_margin: float = 0.25
    retain_tolerance: float = 0.08
    max_new_lights: int = 5
    hot_spot_k: float = 0.4
    n_bins: int = 400
    n_other: int = 2000
    max_hits: int = 2000
    visibility: str = "auto"
    aim: str = "hits"
    max_iter: int = 60
    tol: float = 3e-6
    cg_gtol: float = 1e-5
    softness_schedule: tuple = (0.03, 0.0)
    abs_eps: float = 1e-3
    fd_step: float = 1e-3
    falloff: float = 0.05
    max_lights: int | None = None
    prune_intensity: float = 0.01
    stage1_dofs: tuple = DOF_KINDS
    min_gain: float = 5e-4
    max_deletions_in_a_row: int = 2

    def __post_init__(self):
        from .errors import InvalidArgumentError

        if self.method not in METHODS:
            raise InvalidArgumentError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.visibility not in ("auto", "off", "rays"):
            raise InvalidArgumentError(
                f"visibility must be 'auto', 'off' or 'rays', got {self.visibility!r}"
            )
        if self.aim not in ("hits", "center"):
            raise InvalidArgumentError(f"aim must be 'hits' or 'center', got {self.aim!r}")
        for name in (
            "max_new_lights",
            "n_bins",
            "n_other",
            "max_iter",
            "max_hits",
            "max_deletions_in_a_row",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
                raise InvalidArgumentError(f"{name} must be a non-negative integer, got {v!r}")
        if (
            not isinstance(self.min_gain, (int, float))
            or not np.isfinite(self.min_gain)
            or self.min_gain < 0
        ):
            raise InvalidArgumentError(
                f"min_gain must be a finite number >= 0, got {self.min_gain!r}"
            )
        if not set(self.stage1_dofs) <= set(DOF_KINDS):
            raise InvalidArgumentError(
                f"stage1_dofs must be drawn from {DOF_KINDS}, got {self.stage1_dofs!r}"
            )
        if self.max_hits < 1:
            raise InvalidArgumentError(f"max_hits must be >= 1, got {self.max_hits}")
        if self.n_bins < 6:
            raise InvalidArgumentError(f"n_bins must be >= 6, got {self.n_bins}")
        for name in (
            "threshold",
            "compliance_floor",
            "compliance_margin",
            "hot_spot_k",
            "tol",
            "cg_gtol",
            "abs_eps",
            "fd_step",
            "falloff",
        ):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
                raise InvalidArgumentError(f"{name} must be a finite number >= 0, got {v!r}")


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

    Attributes
    ----------
    lights : list of Spotlight, the rig after the solve (the designer's lights if accepted)
    objective : float, final exact f
    history : list of float, exact f after every accepted stage (first entry: the start)
    seconds : float, wall time of the whole solve
    stages : list of StageReport
    added, removed : int, lights added and removed
    effects : Effects simulated
    backend : str
    warnings : list of str
    success : bool, threshold and compliance floor reached
    compliance : dict, per stroke and per pen fraction of painted vertices that complied
    evaluations : int, objective evaluations (gradient evaluations count once)
    accepted : bool, whether the designer took these lights
    """

    lights: list
    objective: float
    history: list
    seconds: float
    stages: list
    added: int
    removed: int
    effects: object
    backend: str
    warnings: list = field(default_factory=list)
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


def minimize_stage(objective: Objective, options: SolveOptions, tick=None):
    """Minimise f over the enabled DOFs; returns ``(x, f_exact)`` of the best point seen.

    ``tick()`` is called after every iteration (a viewer pumps its event loop there).
    """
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

        def fun(x):
            f = objective(x)
            consider(x, f)
            return f

        def jac(x):
            return paper_gradient(fun, x, fun(x), options.fd_step)

        optimize.minimize(
            fun,
            x0,
            jac=jac,
            method="CG",
            callback=callback,
            options={"maxiter": options.max_iter, "gtol": options.cg_gtol},
        )
        return best[0], best[1]

    x = x0
    bounds = params.bounds()
    has_grad = getattr(objective.backend, "has_gradient", False)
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
        res = optimize.minimize(
            fun, x, jac=jac, method="L-BFGS-B", bounds=bounds, options=lbfgs, callback=callback
        )
        x = np.clip(res.x, [b[0] for b in bounds], [b[1] for b in bounds])
        consider(x, objective(x))
    return best[0], best[1]


def enabled_kinds(user_dofs, stage_kinds):
    """DOF kinds a light optimises in a stage: the stage's, less those the user disabled."""
    return {k for k in stage_kinds if user_dofs.get(k, True)}


ALL = set(DOF_KINDS)
INTENSITY = {"intensity"}


def staged_solve(
    lights, user_dofs, frame, backend, make_sphere, options: SolveOptions, compliance, progress=None
):
    """Run the paper's stages from ``lights``.

    Parameters
    ----------
    lights : list of Spotlight
    user_dofs : list of dict, per light ``{kind: bool}``; disabled kinds never move
    frame : Frame of the problem
    backend : ObjectiveBackend with the problem set
    make_sphere : callable (rig) -> LightSphere, scored lazily for the rig new lights join
        (stage 1 may already succeed)
    compliance : callable (lights) -> (dict, bool), the stopping test's view of the strokes
    progress : callable (stage: str, fraction: float), optional

    Returns
    -------
    dict with lights, dofs, f, history, stages, added, removed, success, compliance, warnings
    """
    report = progress or (lambda stage, fraction: None)
    stages, warnings = [], []
    rig, dofs = list(lights), [dict(d) for d in user_dofs]

    def objective_for(rig_, kinds):
        return Objective(backend, RigParameters(rig_, frame, kinds))

    current = {"stage": "start", "fraction": 0.0}

    def report_stage(stage, fraction):
        current.update(stage=stage, fraction=fraction)
        report(stage, fraction)

    def tick():  # per optimiser iteration: the same stage and fraction, so a GUI stays live
        report(current["stage"], current["fraction"])

    def run_stage(name, rig_, kinds, f_before):
        t = time.perf_counter()
        e0 = backend.evaluations
        obj = objective_for(rig_, kinds)
        x, f = minimize_stage(obj, options, tick if progress else None)
        new_rig = obj.params.spotlights(x)
        stages.append(
            StageReport(name, f_before, f, backend.evaluations - e0, time.perf_counter() - t, False)
        )
        return new_rig, f

    retain_weight = 0.1  # w2: the backend's group-1 sum is w2 * mean |c - t| over V_other

    def retain_error(rig_):
        return float(objective_for(rig_, [set()] * len(rig_)).terms(np.zeros(0))[1] / retain_weight)

    def judge(rig_, f_):
        """The stopping test: f below T_f, every pen's strokes met, the rest kept."""
        comp_, ok_ = compliance(rig_)
        return comp_, f_ < options.threshold and ok_ and retain_error(
            rig_
        ) <= options.retain_tolerance

    def preference(candidate):
        """Order candidate rigs: success first; then the rest of the model kept; then f."""
        rig_, f_, success_ = candidate[0], candidate[2], candidate[4]
        return (not success_, retain_error(rig_) if success_ else 0.0, f_)

    def greedy(rig_, dofs_, f_, label):
        """Add hot-spot lights to ``rig_`` (paper 4.4).

        Returns (rig, dofs, f, added, success, path) with ``path`` the f after each kept light.
        """
        report_stage(f"scoring the sphere of lights ({label})", 0.2)
        sphere = make_sphere(rig_)
        added = attempts = deleted_in_a_row = 0
        success, path = False, []
        while added < options.max_new_lights and attempts < options.max_new_lights + 2:
            ratio = sphere.hot_spot_ratio()
            if ratio > options.hot_spot_k:
                stages.append(
                    StageReport(
                        f"{label}: hot-spot test",
                        f_,
                        f_,
                        0,
                        0.0,
                        False,
                        f"no clear hot spot (std/max = {ratio:.2f} > K)",
                    )
                )
                break
            b = sphere.best()
            new = sphere.initial_light(b, aim=options.aim)
            sphere.attenuate(b)
            trial_rig = rig_ + [new]
            attempts += 1
            report_stage(
                f"adding light {added + 1}", 0.2 + 0.7 * attempts / (options.max_new_lights + 2)
            )
            kinds = [enabled_kinds(d, INTENSITY) for d in dofs_] + [set(ALL)]
            trial, f_new = run_stage(f"{label}: add light at bin {b}", trial_rig, kinds, f_)
            if not f_new < f_ - options.min_gain:
                stages[-1].note = f"deleted: f did not decrease by min_gain ({options.min_gain})"
                deleted_in_a_row += 1
                if deleted_in_a_row >= options.max_deletions_in_a_row:
                    # the paper's "thrashing" (section 7): add, find f worse, delete, again
                    stages[-1].note += f"; stopped after {deleted_in_a_row} deletions in a row"
                    break
                continue
            deleted_in_a_row = 0
            rig_, f_ = trial, f_new
            dofs_ = dofs_ + [{k: True for k in DOF_KINDS}]
            stages[-1].accepted = True
            path.append(f_)
            added += 1
            _, success = judge(rig_, f_)
            if success:
                break
            stages[-1].note = "kept; frozen to intensity for the next stage"
        return rig_, dofs_, f_, added, success, path

    f = objective_for(rig, [set()] * len(rig))(np.zeros(0))
    history = [f]
    moved = None  # stage 1's rig when it relights the rest of the model
    report_stage("start", 0.0)
    if rig:
        report_stage("move existing lights", 0.05)
        kinds = [enabled_kinds(d, set(options.stage1_dofs)) for d in dofs]
        trial, f_new = run_stage("move existing lights", rig, kinds, f)
        if f_new < f:
            # Moving the existing lights relights everything: keep it outright only when the
            # rest changes by at most half the tolerance; otherwise new lights are tried
            # first and the moved rig competes with them as a candidate.
            if retain_error(trial) <= options.retain_tolerance / 2:
                rig, f = trial, f_new
                stages[-1].accepted = True
                history.append(f)
            else:  # it relights the whole model: see first whether new lights do better
                moved = (trial, [dict(d) for d in dofs], f_new, 0, judge(trial, f_new)[1], [f_new])
                err = retain_error(trial)
                stages[
                    -1
                ].note = f"set aside: changes the rest of the model (retain error {err:.3f})"
    _, success = judge(rig, f)
    candidates = [(rig, dofs, f, 0, success, [])]
    if not success and options.max_new_lights > 0:
        candidates[0] = greedy(rig, dofs, f, "new lights")
    if moved is not None:
        candidates.append(moved)
        if not candidates[0][4] and not moved[4] and options.max_new_lights > 0:
            # Neither works alone: keep the moved lights and add fill lights to them (the
            # sphere then also scores where the rest of the model fell below its target).
            fill = greedy(moved[0], moved[1], moved[2], "fill lights")
            candidates.append(fill[:5] + ([moved[2]] + fill[5],))
    best = min(candidates, key=preference)
    rig, dofs, f, added, success, path = best
    history += path
    if best is not candidates[0]:
        stages.append(StageReport("choice", history[0], f, 0, 0.0, True, "kept the moved lights"))
    removed = 0
    # Prune lights the solve switched off (keeps the rig small and exportable).
    keep = [i for i, s in enumerate(rig) if s.intensity >= options.prune_intensity]
    if len(keep) < len(rig) and keep:
        f_pruned = objective_for([rig[i] for i in keep], [set()] * len(keep))(np.zeros(0))
        if f_pruned <= f + 1e-6:
            removed += len(rig) - len(keep)
            rig, dofs, f = [rig[i] for i in keep], [dofs[i] for i in keep], f_pruned
            history.append(f)
    comp, success = judge(rig, f)
    if f < options.threshold and not success:
        warnings.append(
            f"f fell below the threshold but some strokes are not met (see compliance) or the rest "
            f"of the model changed (retain error {retain_error(rig):.3f} > "
            f"{options.retain_tolerance})"
        )
    elif not success:
        warnings.append(f"threshold not reached: f = {f:.4f} (T_f = {options.threshold})")
    report_stage("done", 1.0)
    return dict(
        lights=rig,
        dofs=dofs,
        f=f,
        history=history,
        stages=stages,
        added=added,
        removed=removed,
        success=success,
        compliance=comp,
        warnings=warnings,
    )


def merge_lights(lights, max_lights: int):
    """Cluster lights down to ``max_lights`` (paper 5.3): repeatedly merge the two whose
    positions are closest in angle about their common focal region; the merged light sits
    between them, aims between them, sums their intensities and covers both cones."""
    from .spotlight import MAX_INTENSITY

    lights = list(lights)
    while len(lights) > max(1, max_lights):
        best, pair = np.inf, None
        for i in range(len(lights)):
            for j in range(i + 1, len(lights)):
                a, b = lights[i].direction, lights[j].direction
                d = np.linalg.norm(np.subtract(lights[i].position, lights[j].position)) + (
                    1 - a @ b
                )
                if d < best:
                    best, pair = d, (i, j)
        i, j = pair
        A, B = lights[i], lights[j]
        wa = A.intensity / max(A.intensity + B.intensity, 1e-12)
        pos = wa * np.asarray(A.position) + (1 - wa) * np.asarray(B.position)
        focal = wa * np.asarray(A.focal_point) + (1 - wa) * np.asarray(B.focal_point)
        if np.allclose(pos, focal):
            focal = pos + A.direction
        merged = A.replace(
            position=pos,
            focal_point=focal,
            intensity=min(A.intensity + B.intensity, MAX_INTENSITY),
            cone_angle=max(A.cone_angle, B.cone_angle),
        )
        lights = [s for k, s in enumerate(lights) if k not in pair] + [merged]
    return lights
