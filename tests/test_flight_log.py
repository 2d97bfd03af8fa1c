"""The learners' update report and the mission's flight log (mission.flight_log)."""

import pytest

from pfcbg.actions import Action
from pfcbg.learner import TableChange, Transition
from pfcbg.registry import make_learner
from pfcbg.rewards import Reward
from pfcbg.states import Task, WindowState

S1, S2 = WindowState.S1, WindowState.S2


def _steps() -> list[Transition]:
    return [
        Transition(S2, Action.LEFT, Reward(-300.0, -320.0), S1),
        Transition(S1, Action.LEFT, Reward(-300.0, -310.0), S1),
        Transition(S1, Action.UP, Reward(-300.0, -315.0), S1),
    ]


def test_pfcbg_reports_its_deltas_and_the_entries_it_wrote() -> None:
    pl = make_learner("pfcbg", task=Task.WINDOW, seed=0)
    assert pl.last_update is None
    pl.reset_episode(Reward(-600.0, -550.0))
    pl.learn(_steps()[0])
    rep = pl.last_update
    assert rep is not None
    # r(t+1) = -320, r(t) = -550, V = 0 everywhere: delta_v = -320, delta_p = 230
    assert rep.term("delta_v") == -320.0 and rep.term("delta_p") == 230.0
    assert rep.term("r_prev") == -550.0 and rep.term("r_next") == -320.0
    assert (rep.term("v_s"), rep.term("v_next")) == (0.0, 0.0)
    alpha, beta = pl.config.alpha, pl.config.beta
    assert set(rep.changes) == {
        TableChange("V", S2, None, None, alpha * -320.0),
        TableChange("P", S2, Action.LEFT, None, beta * 230.0),
    }
    pl.learn(_steps()[1])
    rep = pl.last_update
    assert rep is not None and rep.term("delta_p") == pytest.approx(10.0)
    (p_change,) = [c for c in rep.changes if c.table == "P"]
    assert (p_change.state, p_change.action, p_change.before) == (S1, Action.LEFT, None)
    with pytest.raises(Exception, match="no term"):
        rep.term("td_error")


def test_q_learning_reports_its_td_error() -> None:
    q = make_learner("q-learning", task=Task.WINDOW, seed=0)
    q.reset_episode(Reward(-600.0, -550.0))
    q.learn(_steps()[0])
    rep = q.last_update
    assert rep is not None
    assert rep.term("td_error") == -300.0  # R_b + 0.9 * 0 - 0
    assert rep.changes == (TableChange("Q", S2, Action.LEFT, None, q.config.alpha * -300.0),)


def test_the_report_does_not_change_learning() -> None:
    """Two learners, one read after every step: the same tables and the same choices."""
    a = make_learner("actor-critic", task=Task.WINDOW, seed=3)
    b = make_learner("actor-critic", task=Task.WINDOW, seed=3)
    for learner in (a, b):
        learner.reset_episode(Reward(-600.0, -550.0))
    for t in _steps() * 5:
        for learner in (a, b):
            learner.choose(t.state)
            learner.learn(t)
        assert a.last_update is not None and a.last_update.term("delta") != 0.0  # a is read
    assert a.tables() == b.tables()
    assert a.rng_state() == b.rng_state()


def test_a_learner_that_learns_nothing_reports_nothing_changed() -> None:
    oracle = make_learner("oracle", task=Task.WINDOW, seed=0)
    oracle.reset_episode(Reward(-600.0, -550.0))
    oracle.learn(_steps()[0])
    assert oracle.last_update is not None
    assert oracle.last_update.terms == () and oracle.last_update.changes == ()
