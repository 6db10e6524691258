"""A small, explicit state machine for behaviours: states, entry actions, guarded transitions.

A behaviour is a list of :class:`State`; each has an optional entry action (called once with
the time when the state is entered: set a reference, add or remove a task or a contact) and
:class:`Transition` s, each with a :class:`Condition` over a :class:`Context`: the time spent
in the state and the latest *signals*, a mapping name → number (CoM error [m], measured
contact forces [N], joint errors [rad], ...) that the caller reads from the sensors every tick
and passes to :meth:`StateMachine.step`. The machine knows no robot: it can be driven by
recorded values, and is tested that way.

At most one transition fires per step (the first of the state's list whose condition holds),
so each phase lasts at least one step. The phases visited are logged as
``{name, start_s, end_s}``.

Example::

    machine = StateMachine(
        [
            State("wait", transitions=[Transition("shift", after(1.0))]),
            State("shift", on_entry=lambda t: ..., transitions=[
                Transition("done", below("com_error", 0.01, absolute=True) & after(0.5))]),
            State("done", final=True),
        ]
    )
    machine.start(0.0)
    for t, signals in recorded:
        machine.step(t, signals)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

from ..exceptions import ChoiceError, InvalidParameter, require_number

#: Signals: name → value (SI units: [m], [N], [rad], ...).
Signals = Mapping[str, float]


@dataclass(frozen=True)
class Context:
    """What a condition sees at one step.

    Attributes:
        t: Time of the step [s].
        time_in_state: t minus the time the current state was entered [s].
        signals: The signals of the step.
    """

    t: float
    time_in_state: float
    signals: Signals


@dataclass(frozen=True)
class Condition:
    """A named predicate over a :class:`Context`; combine with ``&``, ``|`` and ``~``.

    Attributes:
        test: The predicate.
        description: What it tests, for humans (e.g. ``"|com_error_y| < 0.01"``).
    """

    test: Callable[[Context], bool]
    description: str

    def __call__(self, context: Context) -> bool:
        """Whether the condition holds in ``context``."""
        return bool(self.test(context))

    def __and__(self, other: Condition) -> Condition:
        return Condition(
            lambda c: self(c) and other(c), f"({self.description} and {other.description})"
        )

    def __or__(self, other: Condition) -> Condition:
        return Condition(
            lambda c: self(c) or other(c), f"({self.description} or {other.description})"
        )

    def __invert__(self) -> Condition:
        return Condition(lambda c: not self(c), f"not {self.description}")

    def __str__(self) -> str:
        return self.description


def after(seconds: float) -> Condition:
    """True once the state has lasted ``seconds`` [s] (>= 0)."""
    seconds = require_number("seconds", seconds)
    if seconds < 0:
        raise InvalidParameter("seconds", seconds, "must be >= 0 s")
    return Condition(lambda c: c.time_in_state >= seconds - 1e-12, f"after {seconds:g} s")


def _signal(context: Context, name: str) -> float:
    if name not in context.signals:
        raise ChoiceError("signal", name, list(context.signals))
    return float(context.signals[name])


def below(signal: str, threshold: float, *, absolute: bool = False) -> Condition:
    """True when the signal (its absolute value if ``absolute``) is below ``threshold``.

    Raises (when evaluated): ChoiceError if the step's signals have no ``signal``.
    """
    threshold = require_number("threshold", threshold)
    if absolute:
        return Condition(
            lambda c: abs(_signal(c, signal)) < threshold, f"|{signal}| < {threshold:g}"
        )
    return Condition(lambda c: _signal(c, signal) < threshold, f"{signal} < {threshold:g}")


def above(signal: str, threshold: float, *, absolute: bool = False) -> Condition:
    """True when the signal (its absolute value if ``absolute``) is above ``threshold``."""
    threshold = require_number("threshold", threshold)
    if absolute:
        return Condition(
            lambda c: abs(_signal(c, signal)) > threshold, f"|{signal}| > {threshold:g}"
        )
    return Condition(lambda c: _signal(c, signal) > threshold, f"{signal} > {threshold:g}")


@dataclass(frozen=True)
class Transition:
    """Go to ``target`` when ``condition`` holds.

    Attributes:
        target: Name of the next state.
        condition: When to go.
    """

    target: str
    condition: Condition


@dataclass(frozen=True)
class State:
    """One state of a behaviour.

    Attributes:
        name: Unique name (the phase name in the log).
        on_entry: Called as ``on_entry(t)`` when the state is entered at time t [s].
        transitions: Tried in order at every step.
        final: The behaviour is complete in this state (no transitions allowed).
    """

    name: str
    on_entry: Callable[[float], None] | None = None
    transitions: Sequence[Transition] = ()
    final: bool = False


@dataclass
class Phase:
    """A visited state: ``name`` from ``start_s`` to ``end_s`` [s] (None while current)."""

    name: str
    start_s: float
    end_s: float | None = None

    def to_dict(self) -> dict[str, object]:
        """``{name, start_s, end_s}``."""
        return {"name": self.name, "start_s": self.start_s, "end_s": self.end_s}


@dataclass
class StateMachine:
    """Runs a list of states from ``initial`` (the first state by default).

    Args:
        states: The states (unique names; every transition's target declared).
        initial: Name of the first state.

    Raises:
        InvalidParameter: No states, a duplicate name, a final state with transitions.
        ChoiceError: A transition's target or ``initial`` is not a declared state.
    """

    states: Sequence[State]
    initial: str | None = None
    phases: list[Phase] = field(default_factory=list, init=False)
    _by_name: dict[str, State] = field(default_factory=dict, init=False, repr=False)
    _entered: float = field(default=math.nan, init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.states:
            raise InvalidParameter("states", self.states, "a state machine needs a state")
        for state in self.states:
            if state.name in self._by_name:
                raise InvalidParameter("states", state.name, "duplicate state name")
            if state.final and state.transitions:
                raise InvalidParameter(state.name, state.transitions, "a final state has none")
            self._by_name[state.name] = state
        names = list(self._by_name)
        for state in self.states:
            for transition in state.transitions:
                if transition.target not in self._by_name:
                    raise ChoiceError(f"target of {state.name!r}", transition.target, names)
        if self.initial is None:
            self.initial = self.states[0].name
        elif self.initial not in self._by_name:
            raise ChoiceError("initial", self.initial, names)

    @property
    def started(self) -> bool:
        """Whether :meth:`start` was called."""
        return bool(self.phases)

    @property
    def state(self) -> str:
        """Name of the current state."""
        if not self.phases:
            raise InvalidParameter("state_machine", "not started", "call start(t) first")
        return self.phases[-1].name

    @property
    def finished(self) -> bool:
        """Whether the current state is final."""
        return self.started and self._by_name[self.state].final

    def start(self, t: float) -> None:
        """Enter the initial state at time t [s] (runs its entry action)."""
        if self.started:
            raise InvalidParameter("state_machine", "started", "start() once")
        self._enter(str(self.initial), require_number("t", t))

    def step(self, t: float, signals: Signals) -> str:
        """Evaluate the current state's transitions at time t [s]; fire the first that holds.

        Args:
            t: Time [s], not before the current state's entry.
            signals: The signals the conditions read.

        Returns:
            The name of the current state after the step.

        Raises:
            InvalidParameter: Not started, or t before the current state was entered.
        """
        t = require_number("t", t)
        current = self._by_name[self.state]
        if t < self._entered:
            raise InvalidParameter(
                "t", t, f"before the entry of {current.name!r} ({self._entered})"
            )
        context = Context(t, t - self._entered, signals)
        for transition in current.transitions:
            if transition.condition(context):
                self.phases[-1].end_s = t
                self._enter(transition.target, t)
                break
        return self.state

    def stop(self, t: float) -> None:
        """Close the current phase at time t [s] (the run ended); the state is kept."""
        if self.phases and self.phases[-1].end_s is None:
            self.phases[-1].end_s = require_number("t", t)

    def phase_log(self) -> list[dict[str, object]]:
        """The phases as ``[{name, start_s, end_s}, ...]``."""
        return [p.to_dict() for p in self.phases]

    def _enter(self, name: str, t: float) -> None:
        self.phases.append(Phase(name, t))
        self._entered = t
        action = self._by_name[name].on_entry
        if action is not None:
            action(t)
