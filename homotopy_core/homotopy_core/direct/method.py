"""Direct homotopy method of seed section 5: maximise (or minimise) a cost on constraints.

The unknowns eta hold states and inputs only (no costates). With the constraints
phi_D(eta) = 0 and the cost J(eta), the seed appends the cost as one more equation
(Eq. 28)::

    f_D(eta) = [phi_D(eta); J(eta) - J1],

and follows the homotopy F_D(eta, alpha) = f_D(eta) - (1 - alpha) f_D(eta0) (Eq. 29). Since
f_D has fewer equations than unknowns, the path is the minimum-norm solution of
dF_D = 0 (Eq. 30)::

    d eta / d alpha = -A^T (A A^T)^-1 f_D(eta0),     A = d f_D / d eta.

STEP-1 integrates Eq. 30 from any eta0 to alpha = 1 with J1 on the reachable side of the
optimum, which lands on phi_D = 0. STEP-2 starts there with J1 beyond the optimum: along
its path phi_D stays zero while J moves linearly in alpha, so the path ends where J
cannot move any further on the constraints, i.e. at the optimum, where the cost
gradient falls into the span of the constraint gradients and A A^T becomes singular.
STEP-2 monitors that singularity (log-determinant and smallest eigenvalue of A A^T)
and extrapolates to it.

Every linear system is a Cholesky factorization of the Gram matrix A A^T. The number
of factorizations is fixed by :class:`DirectOptions` alone (see
:attr:`DirectOptions.linear_solves`), whatever the problem data.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import scipy.linalg
import scipy.sparse

from ..result import SingularSystemError, SolveResult, SolveStatus
from ..validation import whole_number

INVERSE_ITERATIONS = 3
"""Inverse-iteration sweeps (on the Cholesky factor) for the smallest eigenvalue of A A^T."""
APPROACH_RATIO = 0.5
"""Largest fraction of the predicted distance to the fold that one STEP-2 step covers."""
APPROACH_FLOOR = 1e-7
"""Distance in alpha to the predicted fold that the last STEP-2 step aims at; closer, the
determinant is dominated by round-off and STEP-2 stops."""
PATH_TOL = 1e-4
"""Largest max-norm of F_D(eta, alpha) (Eq. 29), relative to max(1, |f_D(eta1)|), accepted on
the STEP-2 path; a larger value means the step jumped over the fold."""
CONSTRAINT_TOL = 1e-8
"""Max-norm of phi_D at the optimum below which the solve is reported converged."""
FOLD_GAP_TOL = 1e-3
"""Largest distance in alpha from the last STEP-2 point to the predicted fold for a converged
solve. Near the fold eta moves like sqrt(fold - alpha), so the optimum extrapolated linearly
from the last two points is further off the larger this gap: on the launch problem (N = 30)
gaps of 1e-3, 9e-3, 0.08 and 0.2 gave J errors of 3e-5, 1.5e-4, 5.6e-4 and 1.6e-3 (about the
discretisation error at N = 50 for the first); the default options end 1e-7 before the fold."""


class DirectProblem(Protocol):
    """Constraints and cost of a transcribed optimal-control problem (seed Eq. 28).

    ``n`` unknowns, ``m`` constraints, ``m + 1 <= n``.
    """

    maximize: bool
    """True to maximise J, False to minimise it."""

    @property
    def size(self) -> int:
        """Number of unknowns n."""
        ...

    def constraints(self, eta: np.ndarray) -> np.ndarray:
        """phi_D(eta), shape (m,)."""
        ...

    def constraints_jacobian(self, eta: np.ndarray) -> scipy.sparse.spmatrix | np.ndarray:
        """d phi_D / d eta, shape (m, n)."""
        ...

    def cost(self, eta: np.ndarray) -> float:
        """J(eta)."""
        ...

    def cost_gradient(self, eta: np.ndarray) -> np.ndarray:
        """dJ / d eta, shape (n,)."""
        ...


RK4_STAGES = 4
"""Linear solves (factorizations) of one :func:`rk4_step` (one per stage)."""

Rhs = Callable[[np.ndarray, float], np.ndarray]


def rk4_step(rhs: Rhs, z: np.ndarray, alpha: float, dalpha: float) -> np.ndarray:
    """One classical RK4 step of ``dz/dalpha = rhs(z, alpha)``.

    Parameters
    ----------
    rhs : callable
        ``rhs(z, alpha) -> dz``, arrays of shape (n,). May raise
        :class:`~homotopy_core.result.SingularSystemError`.
    z : ndarray, shape (n,)
    alpha, dalpha : float

    Returns
    -------
    ndarray, shape (n,)
    """
    k1 = rhs(z, alpha)
    k2 = rhs(z + 0.5 * dalpha * k1, alpha + 0.5 * dalpha)
    k3 = rhs(z + 0.5 * dalpha * k2, alpha + 0.5 * dalpha)
    k4 = rhs(z + dalpha * k3, alpha + dalpha)
    return z + (dalpha / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


@dataclass(frozen=True)
class DirectOptions:
    """Method options of the direct homotopy, separate from the problem.

    Parameters
    ----------
    step1_steps : int
        Fixed RK4 steps of STEP-1 over alpha in [0, 1].
    dalpha : float
        Largest STEP-2 step (seed: 0.02). STEP-2 takes ``ceil(1 / dalpha) + approach_steps``
        steps: steps of ``dalpha`` while the fold is far, then steps covering at most
        :data:`APPROACH_RATIO` of the predicted distance to it, so the whole budget sharpens
        the fold estimate.
    approach_steps : int
        STEP-2 steps beyond those needed to cross [0, 1] at ``dalpha``: the least number of
        steps left for the approach, even when the fold lies close to alpha = 1.
    corrector_steps : int
        Gauss-Newton minimum-norm corrections ``eta -= A^T (A A^T)^-1 r``, applied to f_D
        after STEP-1 and to phi_D at the extrapolated optimum. Not in the seed (0 restores
        it); they remove the RK4 drift from the constraints.
    """

    step1_steps: int = 50
    dalpha: float = 0.02
    approach_steps: int = 10
    corrector_steps: int = 2

    def __post_init__(self) -> None:
        """Validate (ValueError), as HomotopyOptions does."""
        whole_number(self.step1_steps, "step1_steps", 1)
        whole_number(self.approach_steps, "approach_steps", 0)
        whole_number(self.corrector_steps, "corrector_steps", 0)
        if not (isinstance(self.dalpha, numbers.Real) and math.isfinite(self.dalpha) and 0.0 < self.dalpha <= 1.0):
            raise ValueError(f"dalpha must be in (0, 1], got {self.dalpha!r}")

    @property
    def step2_steps(self) -> int:
        """RK4 steps of STEP-2: ``ceil(1 / dalpha) + approach_steps``."""
        return math.ceil(1.0 / self.dalpha - 1e-9) + self.approach_steps

    @property
    def linear_solves(self) -> int:
        """Cholesky factorizations of one solve, fixed by the options.

        STEP-1: ``4 * step1_steps + corrector_steps``; STEP-2: ``4 * step2_steps + 1`` (the
        first stage of each step also gives the monitor, plus the monitor at the end);
        projection of the optimum: ``corrector_steps``. A rejected STEP-2 step costs the
        same as an accepted one, except when a Gram matrix was not positive definite: the
        stages after it are skipped, and the solve reports the smaller count it used. A
        solve that fails in STEP-1 or the early stop of :data:`APPROACH_FLOOR` also uses less.
        """
        step1 = RK4_STAGES * self.step1_steps + self.corrector_steps
        step2 = RK4_STAGES * self.step2_steps + 1
        return step1 + step2 + self.corrector_steps


@dataclass
class DirectResult(SolveResult):
    """Outcome of the two-step direct homotopy (``cost``: J(eta); the other base fields: :class:`SolveResult`).

    Attributes
    ----------
    eta : ndarray, shape (n,)
        The optimum (extrapolated to the singular alpha and projected on phi_D = 0), or
        the last iterate when the solve failed.
    alpha : float
        Extrapolated singular alpha of STEP-2, or the alpha where the solve stopped.
    cost_on_path : float
        J along the STEP-2 path at ``alpha``: ``J(eta1) + (J1_step2 - J(eta1)) * alpha``
        (Eq. 29), ``J1_step1 + (J1_step2 - J1_step1) * alpha`` once STEP-1 is corrected.
    constraint_norm : float
        Max-norm of phi_D(eta).
    linear_solves : int
        Cholesky factorizations used.
    eta_step1 : ndarray, shape (n,)
        Result of STEP-1.
    monitor : ndarray, shape (k, 3)
        STEP-2 rows ``(alpha, log det(A A^T), sigma_min(A))`` at every step start and end.
    step1_history, step2_history : ndarray, shape (steps + 1, n) or None
        eta after every RK4 step, when recorded (``step1_history[0]`` is eta0).
    """

    eta: np.ndarray
    alpha: float
    cost_on_path: float
    constraint_norm: float
    linear_solves: int
    eta_step1: np.ndarray
    monitor: np.ndarray
    step1_history: np.ndarray | None = field(default=None, repr=False)
    step2_history: np.ndarray | None = field(default=None, repr=False)


@dataclass
class _Counter:
    """Cholesky factorizations done so far."""

    factorizations: int = 0


def _jacobian(problem: DirectProblem, eta: np.ndarray) -> scipy.sparse.csr_matrix:
    """A = d f_D / d eta, shape (m + 1, n): constraint Jacobian with the cost gradient."""
    grad = scipy.sparse.csr_matrix(problem.cost_gradient(eta)[np.newaxis, :])
    return scipy.sparse.vstack([scipy.sparse.csr_matrix(problem.constraints_jacobian(eta)), grad]).tocsr()


def _f_direct(problem: DirectProblem, eta: np.ndarray, j1: float) -> np.ndarray:
    """f_D(eta) of Eq. 28, shape (m + 1,)."""
    return np.append(problem.constraints(eta), problem.cost(eta) - j1)


@dataclass(frozen=True)
class _GramFactor:
    """Banded Cholesky factor of the Gram matrix ``A A^T = L L^T``, shape (k, k).

    ``gram`` is the sparse Gram matrix and ``lower`` the factor in LAPACK lower banded
    storage, shape (bandwidth + 1, k), so ``lower[0]`` is diag L.
    """

    gram: scipy.sparse.csr_matrix
    lower: np.ndarray

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``(A A^T)^-1 rhs``, shape (k,)."""
        return scipy.linalg.cho_solve_banded((self.lower, True), rhs, check_finite=False)


def _gram_cholesky(a: scipy.sparse.csr_matrix, counter: _Counter) -> _GramFactor:
    """Cholesky factor of A A^T in banded storage (the band follows the ordering of eta).

    Raises
    ------
    SingularSystemError
        A A^T is not (numerically) positive definite or not finite.
    """
    gram = (a @ a.T).tocoo()
    counter.factorizations += 1
    if not np.all(np.isfinite(gram.data)):
        raise SingularSystemError("non-finite Jacobian")
    keep = gram.row >= gram.col
    offset = gram.row[keep] - gram.col[keep]
    band = np.zeros((int(offset.max(initial=0)) + 1, gram.shape[0]))
    np.add.at(band, (offset, gram.col[keep]), gram.data[keep])
    try:
        lower = scipy.linalg.cholesky_banded(band, lower=True, check_finite=False)
    except np.linalg.LinAlgError as exc:
        raise SingularSystemError("A A^T is not positive definite") from exc
    return _GramFactor(gram=gram.tocsr(), lower=lower)


def _min_norm_step(a: scipy.sparse.csr_matrix, factor: _GramFactor, rhs: np.ndarray) -> np.ndarray:
    """Minimum-norm solution ``A^T (A A^T)^-1 rhs`` of ``A d = rhs``, shape (n,)."""
    return a.T @ factor.solve(rhs)


def _monitor(factor: _GramFactor) -> tuple[float, float]:
    """log det(A A^T) and sigma_min(A) from the Cholesky factor ``A A^T = L L^T``.

    log det = 2 sum(log diag L). The smallest eigenvalue of A A^T (= sigma_min(A)**2) is the
    Rayleigh quotient after :data:`INVERSE_ITERATIONS` inverse-iteration sweeps, which
    reuse the factor (O(k * bandwidth) each).
    """
    log_det = 2.0 * float(np.sum(np.log(factor.lower[0])))
    v = np.ones(factor.gram.shape[0]) / math.sqrt(factor.gram.shape[0])
    for _ in range(INVERSE_ITERATIONS):
        w = factor.solve(v)
        v = w / np.linalg.norm(w)
    return log_det, math.sqrt(max(float(v @ (factor.gram @ v)), 0.0))


class _Tangent:
    """Right-hand side of Eq. 30, ``d eta / d alpha = -A^T (A A^T)^-1 b`` with b = f_D(eta0).

    Remembers the last point it factorized, so that the monitor at the start of a STEP-2
    step and the first RK4 stage share one factorization.
    """

    def __init__(self, problem: DirectProblem, b: np.ndarray, counter: _Counter) -> None:
        self._problem, self._b, self._counter = problem, b, counter
        self._last: tuple[np.ndarray, np.ndarray, _GramFactor] | None = None

    def _evaluate(self, eta: np.ndarray) -> tuple[np.ndarray, _GramFactor]:
        """Tangent, shape (n,), and the Cholesky factor of A A^T at eta."""
        if self._last is None or not np.array_equal(eta, self._last[0]):
            a = _jacobian(self._problem, eta)
            factor = _gram_cholesky(a, self._counter)
            self._last = (eta.copy(), -_min_norm_step(a, factor, self._b), factor)
        return self._last[1], self._last[2]

    def __call__(self, eta: np.ndarray, _alpha: float) -> np.ndarray:
        return self._evaluate(eta)[0]

    def monitor(self, eta: np.ndarray) -> tuple[float, float]:
        """log det(A A^T) and sigma_min(A) at eta (see :func:`_monitor`)."""
        return _monitor(self._evaluate(eta)[1])


def _gauss_newton(
    problem: DirectProblem, eta: np.ndarray, j1: float | None, steps: int, counter: _Counter
) -> np.ndarray:
    """``steps`` minimum-norm Gauss-Newton corrections on f_D (or on phi_D if j1 is None)."""
    for _ in range(steps):
        if j1 is None:
            a = scipy.sparse.csr_matrix(problem.constraints_jacobian(eta))
            residual = problem.constraints(eta)
        else:
            a = _jacobian(problem, eta)
            residual = _f_direct(problem, eta, j1)
        eta = eta - _min_norm_step(a, _gram_cholesky(a, counter), residual)
    return eta


def _step1(
    problem: DirectProblem, eta0: np.ndarray, j1: float, options: DirectOptions, counter: _Counter
) -> list[np.ndarray]:
    """STEP-1: Eq. 30 from eta0 to alpha = 1 in fixed RK4 steps; returns eta after each step."""
    rhs = _Tangent(problem, _f_direct(problem, eta0, j1), counter)
    dalpha = 1.0 / options.step1_steps
    path = [eta0]
    for k in range(options.step1_steps):
        path.append(rk4_step(rhs, path[-1], k * dalpha, dalpha))
    return path


def _predicted_fold(monitor: list[tuple[float, float, float]]) -> float:
    """alpha where det(A A^T) reaches zero, extrapolated linearly from the last two rows.

    At a fold of the STEP-2 path exactly one eigenvalue of A A^T vanishes, linearly in
    alpha: J(eta(alpha)) is linear in alpha while J is quadratic in eta near its constrained
    extremum, so |eta - eta*| ~ sqrt(alpha* - alpha), the distance of grad J from the span of
    the constraint gradients (hence sigma_min(A)) ~ sqrt(alpha* - alpha), and
    sigma_min**2 ~ alpha* - alpha. The other eigenvalues stay bounded away from zero, so det
    vanishes linearly too. With the ratio ``q = det_k / det_{k-1}`` (scale-free, from the
    log-determinants) the zero of the line is ``alpha_k + (alpha_k - alpha_{k-1}) q / (1 - q)``.
    Returns inf when det is not decreasing.
    """
    (alpha_prev, log_det_prev, _), (alpha_k, log_det_k, _) = monitor[-2], monitor[-1]
    q = math.exp(min(log_det_k - log_det_prev, 0.0))
    if q >= 1.0:
        return math.inf
    return alpha_k + (alpha_k - alpha_prev) * q / (1.0 - q)


def _extrapolate_eta(alphas: tuple[float, float], etas: tuple[np.ndarray, np.ndarray], alpha_fold: float) -> np.ndarray:
    """eta at the fold from the last two path points, linear in s = sqrt(alpha* - alpha).

    Near the fold eta ~ eta* + v s (see :func:`_predicted_fold`), so the line through
    ``(s_{k-1}, eta_{k-1})`` and ``(s_k, eta_k)`` evaluated at s = 0 gives eta*.
    """
    s_prev, s_k = (math.sqrt(max(alpha_fold - a, 0.0)) for a in alphas)
    if s_prev <= s_k:
        return etas[1]
    return etas[1] + (etas[1] - etas[0]) * s_k / (s_prev - s_k)


@dataclass
class _Step2Path:
    """STEP-2 path: ``alphas[k]``, ``etas[k]`` (shape (n,)) and ``monitor[k]`` per point."""

    alphas: list[float]
    etas: list[np.ndarray]
    monitor: list[tuple[float, float, float]]
    stop_reason: str = ""
    rejected: int = 0


def _step_length(alpha: float, fold: float, remaining: int, dalpha: float) -> float:
    """Next STEP-2 step: ``dalpha`` while the fold is far, then a geometric approach.

    With ``d = fold - alpha`` and ``remaining`` steps left, the step is
    ``d * min(APPROACH_RATIO, 1 - (APPROACH_FLOOR / d)**(1 / remaining))``: never more than
    :data:`APPROACH_RATIO` of the way to the predicted singularity, and slow enough that
    the remaining budget ends about :data:`APPROACH_FLOOR` before it.
    """
    distance = fold - alpha
    if not math.isfinite(distance):
        return min(dalpha, 1.0 - alpha)
    fraction = min(APPROACH_RATIO, 1.0 - (APPROACH_FLOOR / distance) ** (1.0 / remaining))
    return min(dalpha, distance * fraction, 1.0 - alpha)


def _path_residual(problem: DirectProblem, eta: np.ndarray, alpha: float, j1: float, b: np.ndarray) -> float:
    """Max-norm of F_D(eta, alpha) = f_D(eta) - (1 - alpha) b (Eq. 29), relative to max(1, |b|)."""
    scale = max(1.0, float(np.max(np.abs(b))))
    return float(np.max(np.abs(_f_direct(problem, eta, j1) - (1.0 - alpha) * b))) / scale


def _step2(
    problem: DirectProblem, eta1: np.ndarray, j1: float, options: DirectOptions, counter: _Counter
) -> _Step2Path:
    """STEP-2: Eq. 30 from eta1 towards the fold of A A^T in ``options.step2_steps`` steps.

    Step lengths follow :func:`_step_length` with the fold predicted by
    :func:`_predicted_fold`. A step whose Gram matrix stops being positive definite, or
    that leaves the path (:data:`PATH_TOL`), crossed the singularity: it is rejected (it
    still uses its place in the budget) and the fold is known to lie before its end,
    which caps the following steps. The path ends at alpha = 1 (no fold: j1_step2 is not
    beyond the optimum) or early when the predicted fold is closer than
    :data:`APPROACH_FLOOR`.
    """
    b = _f_direct(problem, eta1, j1)
    rhs = _Tangent(problem, b, counter)
    path = _Step2Path(alphas=[0.0], etas=[eta1], monitor=[(0.0, *rhs.monitor(eta1))])
    bound = math.inf
    for remaining in range(options.step2_steps, 0, -1):
        alpha = path.alphas[-1]
        if alpha >= 1.0:
            break
        fold = min(bound, _predicted_fold(path.monitor) if len(path.monitor) > 1 else math.inf)
        if fold - alpha < APPROACH_FLOOR:
            path.stop_reason = f"STEP-2 stopped {fold - alpha:.1e} before the predicted fold"
            break
        dalpha = _step_length(alpha, fold, remaining, options.dalpha)
        try:
            eta = rk4_step(rhs, path.etas[-1], alpha, dalpha)
            if not _path_residual(problem, eta, alpha + dalpha, j1, b) <= PATH_TOL:
                raise SingularSystemError("the step left the path")
            row = (alpha + dalpha, *rhs.monitor(eta))
        except SingularSystemError:
            bound = alpha + dalpha
            path.rejected += 1
            continue
        path.alphas.append(alpha + dalpha)
        path.etas.append(eta)
        path.monitor.append(row)
    return path


def _invalid_input(problem: DirectProblem, eta0: np.ndarray, j1_step1: float, j1_step2: float) -> str:
    """Why the data cannot be solved, or "" when they can."""
    if eta0.ndim != 1 or not np.all(np.isfinite(eta0)):
        return "eta0 must be a finite 1-D array"
    if eta0.size != problem.size:
        return f"eta0 has {eta0.size} values, the problem {problem.size} unknowns"
    if not (math.isfinite(j1_step1) and math.isfinite(j1_step2)):
        return "j1_step1 and j1_step2 must be finite"
    if (j1_step2 > j1_step1) != problem.maximize or j1_step2 == j1_step1:
        side = "above" if problem.maximize else "below"
        return f"j1_step2 must be {side} j1_step1 (J is {'maximised' if problem.maximize else 'minimised'})"
    return ""


def _failure(status: SolveStatus, message: str, eta: np.ndarray, alpha: float, counter: _Counter) -> DirectResult:
    """Result of a solve that did not reach the optimum."""
    return DirectResult(
        **SolveResult.failure(status, message),
        eta=eta,
        alpha=alpha,
        cost_on_path=math.nan,
        constraint_norm=math.nan,
        linear_solves=counter.factorizations,
        eta_step1=eta,
        monitor=np.empty((0, 3)),
    )


def _end_of_path(eta1: np.ndarray, path: _Step2Path) -> tuple[float, np.ndarray, SolveStatus, str]:
    """(alpha, eta, status, message) where STEP-2 ended: the extrapolated fold, or why there is none."""
    fold = _predicted_fold(path.monitor) if len(path.monitor) > 1 else math.inf
    if fold <= 1.0:
        eta = _extrapolate_eta(tuple(path.alphas[-2:]), tuple(path.etas[-2:]), fold)
        message = f"fold of A A^T at alpha={fold:.6f}"
        gap = fold - path.alphas[-1]
        if gap <= FOLD_GAP_TOL:
            return fold, eta, SolveStatus.SUCCESS, message
        message += (
            f", but STEP-2 ended {gap:.1e} before it (> {FOLD_GAP_TOL:.0e}): more approach_steps or a smaller dalpha"
        )
        return fold, eta, SolveStatus.NOT_CONVERGED, message
    if len(path.monitor) < 2:
        return 0.0, eta1, SolveStatus.NOT_CONVERGED, "STEP-2 could not take a step: dalpha too large for this fold?"
    alpha = path.alphas[-1]
    message = f"no singularity of A A^T up to alpha={alpha:.6f}: j1_step2 is not beyond the optimum"
    return alpha, path.etas[-1], SolveStatus.NOT_CONVERGED, message


def _finish(
    problem: DirectProblem,
    eta1: np.ndarray,
    j1_step2: float,
    path: _Step2Path,
    options: DirectOptions,
    counter: _Counter,
) -> DirectResult:
    """Extrapolate the STEP-2 path to its fold, project on phi_D = 0, report."""
    alpha, eta, status, message = _end_of_path(eta1, path)
    try:
        eta = _gauss_newton(problem, eta, None, options.corrector_steps, counter)
    except SingularSystemError as exc:
        status, message = SolveStatus.SINGULAR_JACOBIAN, f"projection on the constraints: {exc}"
    constraint_norm = float(np.max(np.abs(problem.constraints(eta))))
    if not np.all(np.isfinite(eta)):
        status, message = SolveStatus.NON_FINITE, "non-finite optimum"
    elif status is SolveStatus.SUCCESS and not constraint_norm <= CONSTRAINT_TOL:
        status, message = SolveStatus.NOT_CONVERGED, f"constraint norm {constraint_norm:.2e} above {CONSTRAINT_TOL:.0e}"
    j_eta1 = problem.cost(eta1)
    cost, cost_on_path = problem.cost(eta), j_eta1 + (j1_step2 - j_eta1) * alpha
    notes = [
        message,
        f"J = {cost:.8g} (on the path {cost_on_path:.8g})",
        path.stop_reason,
        f"{path.rejected} STEP-2 step(s) rejected" if path.rejected else "",
    ]
    return DirectResult(
        **SolveResult.outcome(status, "; ".join(filter(None, notes)), cost),
        eta=eta,
        alpha=alpha,
        cost_on_path=cost_on_path,
        constraint_norm=constraint_norm,
        linear_solves=counter.factorizations,
        eta_step1=eta1,
        monitor=np.array(path.monitor),
    )


def solve_direct(
    problem: DirectProblem,
    eta0: np.ndarray,
    j1_step1: float,
    j1_step2: float,
    options: DirectOptions | None = None,
    *,
    record: bool = False,
) -> DirectResult:
    """Optimum of ``problem`` by the two-step direct homotopy (seed section 5).

    Parameters
    ----------
    problem : DirectProblem
    eta0 : ndarray, shape (n,)
        Any initial guess (it need not satisfy phi_D = 0).
    j1_step1 : float
        STEP-1 target of J, on the reachable side of the optimum (below it when
        maximising).
    j1_step2 : float
        STEP-2 target of J, beyond the optimum (above it when maximising).
    options : DirectOptions, optional
    record : bool
        Keep eta after every step in ``step1_history`` and ``step2_history``.

    Returns
    -------
    DirectResult
        Never raises for numerical failures or bad data: see ``status``.
    """
    options = options or DirectOptions()
    counter = _Counter()
    try:
        eta0, j1_step1, j1_step2 = np.asarray(eta0, dtype=float), float(j1_step1), float(j1_step2)
    except (TypeError, ValueError):
        return _failure(
            SolveStatus.INVALID_INPUT, "eta0, j1_step1 and j1_step2 must be numeric", np.empty(0), 0.0, counter
        )
    reason = _invalid_input(problem, eta0, j1_step1, j1_step2)
    if reason:
        return _failure(SolveStatus.INVALID_INPUT, reason, eta0, 0.0, counter)
    try:
        step1 = _step1(problem, eta0, j1_step1, options, counter)
        eta1 = _gauss_newton(problem, step1[-1], j1_step1, options.corrector_steps, counter)
    except SingularSystemError as exc:
        return _failure(SolveStatus.SINGULAR_JACOBIAN, f"STEP-1: {exc}", eta0, 0.0, counter)
    if not np.all(np.isfinite(eta1)):
        return _failure(SolveStatus.NON_FINITE, "STEP-1 result", eta1, 1.0, counter)
    step1_residual = float(np.max(np.abs(_f_direct(problem, eta1, j1_step1))))
    if not step1_residual <= CONSTRAINT_TOL:
        message = f"STEP-1 ended with |f_D| = {step1_residual:.2e}: j1_step1 may be unreachable"
        return _failure(SolveStatus.NOT_CONVERGED, message, eta1, 1.0, counter)
    try:
        path = _step2(problem, eta1, j1_step2, options, counter)
    except SingularSystemError as exc:  # at eta1 itself; later steps are rejected inside
        return _failure(SolveStatus.SINGULAR_JACOBIAN, f"STEP-2: {exc}", eta1, 1.0, counter)
    result = _finish(problem, eta1, j1_step2, path, options, counter)
    if record:
        result.step1_history, result.step2_history = np.array(step1), np.array(path.etas)
    return result
