"""The batched damped Gauss--Newton of the search: an arc converging to ``0`` at a root where
the residual is quadratic in it is held there, and a member stops at the floor of its residual."""

from __future__ import annotations

import numpy as np

from kalman.mintime.indirect import shooting
from kalman.mintime.indirect.shooting import (
    COLLAPSE_HALVINGS,
    FLOOR,
    Batch,
    ShrinkingArcs,
    _levenberg_marquardt,
)


def _two_arcs(members: int = 1) -> Batch:
    """``members`` starts of one sequence of two arcs, durations ``(0.3, 0.5)``."""
    tau = np.tile([0.3, 0.5], (members, 1))
    zeros = np.zeros((members, 2))
    return Batch(np.zeros(members, dtype=int), zeros, zeros.astype(bool), np.full(members, 2), tau)


class _Quadratic:
    """``r = (tau_0 - 1, tau_1^2)``: the root ``(1, 0)``, where ``r`` is quadratic in ``tau_1``
    (its Jacobian singular there), so that Gauss--Newton halves ``tau_1`` at every step."""

    def __init__(self) -> None:
        self.evaluations = 0

    def __call__(self, x: np.ndarray, idx: np.ndarray):
        self.evaluations += len(idx)
        r = np.stack([x[:, 0] - 1.0, x[:, 1] ** 2], axis=1)
        J = np.zeros((len(idx), 2, 2))
        J[:, 0, 0] = 1.0
        J[:, 1, 1] = 2.0 * x[:, 1]
        return r, J


def _solve(batch: Batch, residual, collapse, iterations: int = 20):
    return _levenberg_marquardt(
        residual,
        batch.tau.copy(),
        np.ones(2, dtype=bool),
        ~batch.active,
        iterations,
        1e-13,
        collapse=collapse,
    )


def test_halving_is_the_signature_of_the_quadratic_root():
    """Without the rule the arc only halves: after 12 steps it is still about 0.5 / 2**12."""
    batch = _two_arcs()
    x, miss = _solve(batch, _Quadratic(), None, iterations=12)
    assert 0.5 / 2**13 < x[0, 1] < 0.5 / 2**11
    assert miss[0] > 1e-9


def test_an_arc_converging_to_zero_is_held_there():
    """With the rule the arc is set to ``0`` after ``COLLAPSE_HALVINGS`` halvings, and the
    member converges exactly, in a few evaluations instead of twenty."""
    batch = _two_arcs()
    residual = _Quadratic()
    rule = ShrinkingArcs(batch, 0, lambda i, drop: True)
    x, miss = _solve(batch, residual, rule)
    assert x[0, 1] == 0.0 and x[0, 0] == 1.0 and miss[0] == 0.0
    assert rule.held.tolist() == [[False, True]]
    assert residual.evaluations <= COLLAPSE_HALVINGS + 4


def test_an_arc_whose_shorter_sequence_is_not_searched_is_not_held():
    """``reducible`` says no: the arc keeps halving, as without the rule."""
    batch = _two_arcs()
    asked = []

    def reducible(i, drop):
        asked.append((i, drop.tolist()))
        return False

    rule = ShrinkingArcs(batch, 0, reducible)
    x, _ = _solve(batch, _Quadratic(), rule, iterations=12)
    assert asked and asked[0] == (0, [False, True])
    assert x[0, 1] > 0.0 and not rule.held.any()


def test_a_member_stops_once_a_step_fails_at_its_floor(monkeypatch):
    """A residual with a floor of ``1e-12`` (round-off of an integration, say) above the
    tolerance ``1e-13``: the member stops at its first failed step there, not after twenty."""

    class Floored:
        evaluations = 0

        def __call__(self, x, idx):
            self.evaluations += len(idx)
            r = np.stack([x[:, 0] - 1.0, x[:, 1] - 0.5], axis=1)
            r = np.where(np.abs(r) < 1e-12, 1e-12, r)  # never below the floor
            return r, np.broadcast_to(np.eye(2), (len(idx), 2, 2)).copy()

    runs = {}
    for floor in (FLOOR, 0.0):  # the rule, and no rule (the stall of five steps decides)
        monkeypatch.setattr(shooting, "FLOOR", floor)
        residual = Floored()
        _, miss = _solve(_two_arcs(), residual, None)
        runs[floor] = residual.evaluations, float(miss[0])
    assert runs[FLOOR][1] < FLOOR * 1e-13 and runs[0.0][1] < FLOOR * 1e-13
    assert runs[FLOOR][0] == 7 and runs[0.0][0] == 11  # the first failed step ends it


def test_the_search_holds_the_degenerate_arcs_of_zermelos_transfer(monkeypatch):
    """In the default solve of the textbook Zermelo transfer (one singular arc from a start
    on the singular surface), arcs beside it converging to 0 are held there, and the answer
    is the one-arc transfer at the independent root's time."""
    from kalman.analysis.pontryagin import hamiltonian
    from kalman.analysis.singular import singular_feedback
    from kalman.mintime.problem import MinTimeProblem
    from kalman.mintime.search import solve_min_time
    from kalman.textbook.systems import zermelo_shear
    from kalman.textbook.zermelo import one_arc_transfers

    rules: list[ShrinkingArcs] = []

    class Recorded(ShrinkingArcs):
        def __init__(self, *args) -> None:
            super().__init__(*args)
            rules.append(self)

    monkeypatch.setattr(shooting, "ShrinkingArcs", Recorded)
    system = zermelo_shear()
    law = singular_feedback(hamiltonian(system)).control
    start, target = {"x": 0.0, "y": 0.0, "theta": 0.0}, {"x": 1.0, "y": 0.0}
    theta0, T = one_arc_transfers(system, law, start, target, "theta")[0]
    problem = MinTimeProblem(system, -1.0, 1.0, {**start, "theta": theta0}, target)
    solution = solve_min_time(problem)
    assert sum(int(rule.held.sum()) for rule in rules) > 0
    assert solution.kinds == ("singular",) and abs(solution.T - T) < 1e-10
