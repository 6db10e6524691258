"""The state machine's transitions, fed recorded signal values (no simulation)."""

import math

import numpy as np
import pytest

from wbc.behaviors import State, StateMachine, Transition, above, after, below
from wbc.exceptions import ChoiceError, InvalidParameter

DT = 0.01


def _recorded(n: int, **series: np.ndarray) -> list[tuple[float, dict[str, float]]]:
    return [(k * DT, {name: float(v[k]) for name, v in series.items()}) for k in range(n)]


def _machine(entries: list[tuple[str, float]]) -> StateMachine:
    def log(name: str):
        return lambda t: entries.append((name, t))

    return StateMachine(
        [
            State("two_feet", log("two_feet"), [Transition("shift", after(1.0))]),
            State(
                "shift",
                log("shift"),
                [
                    Transition(
                        "lift",
                        after(0.5) & below("com_error", 0.01, absolute=True) & below("fz", 100.0),
                    )
                ],
            ),
            State("lift", log("lift"), [Transition("down", above("height", 0.05))]),
            State("down", log("down"), [Transition("done", above("fz", 50.0))]),
            State("done", log("done"), final=True),
        ]
    )


def test_transitions_fire_on_the_recorded_values_and_log_the_phases():
    """Each transition fires at the first recorded sample where its condition holds:
    after 1 s; then once the CoM error is below 1 cm *and* the leaving foot's force below
    100 N (the force stays high until 2.5 s although the CoM is there at 1.8 s); the lift
    at the first height above 5 cm; touchdown at the first f_z above 50 N."""
    n = 600
    t = np.arange(n) * DT
    com_error = np.where(t < 1.8, 0.05, 0.004)
    fz = np.where(t < 2.5, 150.0, 0.0)
    fz[t >= 4.0] = np.linspace(0, 120, np.count_nonzero(t >= 4.0))  # 0.2 N per tick
    height = np.clip((t - 2.5) * 0.05, 0.0, None)  # 5 cm/s from 2.5 s
    entries: list[tuple[str, float]] = []
    machine = _machine(entries)
    machine.start(0.0)
    for time, signals in _recorded(n, com_error=com_error, fz=fz, height=height):
        machine.step(time, signals)
        if machine.finished:
            break
    machine.stop(time)
    touchdown = t[(t >= 4.0) & (fz > 50.0)][0]
    lifted = t[height > 0.05][0]
    expected = [
        ("two_feet", 0.0, 1.0),
        ("shift", 1.0, 2.5),
        ("lift", 2.5, lifted),
        ("down", lifted, touchdown),
        ("done", touchdown, touchdown),
    ]
    log = machine.phase_log()
    assert [p["name"] for p in log] == [e[0] for e in expected]
    for phase, (_, start, end) in zip(log, expected, strict=True):
        assert phase["start_s"] == pytest.approx(start, abs=1e-12)
        assert phase["end_s"] == pytest.approx(end, abs=1e-12)
    assert entries == [(p["name"], p["start_s"]) for p in log]  # entry actions, once each
    assert machine.state == "done" and machine.finished


def test_touchdown_waits_for_the_force_not_the_clock():
    """With the force never above 50 N, the machine stays in "down" however long it runs."""
    n = 3000
    entries: list[tuple[str, float]] = []
    machine = _machine(entries)
    machine.start(0.0)
    recorded = _recorded(n, com_error=np.zeros(n), fz=np.full(n, 40.0), height=np.full(n, 0.06))
    for time, signals in recorded:
        machine.step(time, signals)
    assert machine.state == "down" and not machine.finished


def test_one_transition_per_step_and_first_listed_wins():
    machine = StateMachine(
        [
            State("a", transitions=[Transition("b", after(0.0)), Transition("c", after(0.0))]),
            State("b", transitions=[Transition("c", after(0.0))]),
            State("c", final=True),
        ]
    )
    machine.start(0.0)
    assert machine.step(0.0, {}) == "b"
    assert machine.step(0.0, {}) == "c"


def test_condition_algebra_and_descriptions():
    cond = (below("x", 1.0) | above("y", 2.0)) & ~after(1.0)
    from wbc.behaviors import Context

    assert cond(Context(0.0, 0.5, {"x": 0.0, "y": 0.0}))
    assert cond(Context(0.0, 0.5, {"x": 5.0, "y": 3.0}))
    assert not cond(Context(0.0, 0.5, {"x": 5.0, "y": 0.0}))
    assert not cond(Context(0.0, 1.5, {"x": 0.0, "y": 0.0}))
    assert str(below("com", 0.01, absolute=True)) == "|com| < 0.01"


def test_bad_machines_and_bad_steps_are_refused():
    with pytest.raises(InvalidParameter, match="needs a state"):
        StateMachine([])
    with pytest.raises(InvalidParameter, match="duplicate"):
        StateMachine([State("a"), State("a")])
    with pytest.raises(ChoiceError, match="ghost"):
        StateMachine([State("a", transitions=[Transition("ghost", after(1.0))])])
    with pytest.raises(InvalidParameter, match="final"):
        StateMachine([State("a", transitions=[Transition("a", after(1.0))], final=True)])
    with pytest.raises(ChoiceError):
        StateMachine([State("a")], initial="b")
    with pytest.raises(InvalidParameter):
        after(-1.0)
    with pytest.raises(InvalidParameter):
        below("x", math.nan)
    machine = StateMachine(
        [State("a", transitions=[Transition("b", below("x", 1.0))]), State("b")]
    )
    with pytest.raises(InvalidParameter, match="start"):
        machine.step(0.0, {"x": 0.0})
    machine.start(1.0)
    with pytest.raises(InvalidParameter, match="start"):
        machine.start(1.0)
    with pytest.raises(InvalidParameter, match="before"):
        machine.step(0.5, {"x": 0.0})
    with pytest.raises(ChoiceError, match="signal"):
        machine.step(1.5, {"y": 0.0})
