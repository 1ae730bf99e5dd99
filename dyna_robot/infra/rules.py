"""A claim's verdict rule, written once: the rule computes the verdict from the measured
numbers and states itself in the evidence, from the same definition.

A ``Test`` is one condition: a sentence with ``{name}`` fields for its thresholds, a
function of the measured values and those thresholds, and the thresholds themselves, so a
number appears once and the sentence cannot say another::

    within = Test("every ratio is within 1 +- {tol}",
                  lambda m, tol: all(abs(r - 1) <= tol for r in m["ratios"]), tol=0.25)

A test answers True, False, or None: *undecided*, where the 95% interval of a measured
value (``stats.intervals``) straddles the threshold the report's words set. The interval
tests are built by the combinators, so each verdict is decided on the interval, never on
the point value alone::

    above("close", 0.5, "trial 3 is near-optimal in more than {threshold:.0%} of the runs")
    below("diff", 0.0, "the paired difference is below {threshold}")
    all_of(test, test, ...), any_of(test, test, ...)  # three-valued and / or

A ``Rule`` orders tests: "untestable" first where the measure cannot decide
(``untestable``: every setting ties, or the source cannot be read), then "not reproduced"
where a precondition fails (``unless``), then "reproduced" if its test holds, then
"partly" if its test holds, else "not reproduced"; a test that is undecided where the
verdict hangs on it gives **inconclusive**, with the number of runs that would decide it
at the observed effect (``Rule.decide``). ``Rule.text`` is the rule sentence that goes into
the claim's evidence (``claim_by_rule``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping

from .experiment import INCONCLUSIVE, NOT_REPRODUCED, PARTLY, REPRODUCED, UNTESTABLE, claim
from ..stats.intervals import describe, is_measure, runs_to_decide


@dataclass(frozen=True)
class Test:
    """One condition on the measured values: ``check(measured, **params)`` gives True,
    False, or None (undecided: an interval straddles the threshold)."""

    __test__ = False  # a condition, not a pytest test class

    sentence: str
    check: Callable[..., bool | None]
    params: dict = field(default_factory=dict)
    # the (measure key, threshold) pairs an interval test compares: what runs_to_decide reads
    bounds: tuple = ()

    def __init__(self, sentence: str, check: Callable[..., bool | None], *, bounds=(), **params):
        object.__setattr__(self, "sentence", sentence)
        object.__setattr__(self, "check", check)
        object.__setattr__(self, "params", dict(params))
        object.__setattr__(self, "bounds", tuple(bounds))
        self.text  # a sentence naming a threshold it is not given fails here, at definition

    @property
    def text(self) -> str:
        return self.sentence.format(**self.params)

    def holds(self, measured: Mapping) -> bool | None:
        result = self.check(measured, **self.params)
        return None if result is None else bool(result)

    def undecided(self, measured: Mapping) -> list[tuple[dict, float]]:
        """The (measure, threshold) pairs whose interval straddles the threshold."""
        out = []
        for key, threshold in self.bounds:
            m = measured[key]
            low, high = m["interval"]
            if low <= threshold <= high and not m["method"].startswith("exact"):
                out.append((m, threshold))
        return out


def _interval(measured: Mapping, key: str) -> tuple[float, float]:
    m = measured[key]
    if not is_measure(m):
        raise TypeError(f"{key!r} must be a measure of stats.intervals (value, interval, n), "
                        f"got {m!r}")
    return m["interval"]


def above(key: str, threshold: float, sentence: str) -> Test:
    """True where the 95% interval of ``measured[key]`` lies wholly above ``threshold``,
    False where it lies at or below it, None (undecided) where it straddles it."""
    def check(m, threshold):
        low, high = _interval(m, key)
        return True if low > threshold else False if high <= threshold else None
    return Test(sentence, check, bounds=((key, threshold),), threshold=threshold)


def below(key: str, threshold: float, sentence: str) -> Test:
    """True where the 95% interval lies wholly below ``threshold``, False where it lies at
    or above it, None where it straddles it."""
    def check(m, threshold):
        low, high = _interval(m, key)
        return True if high < threshold else False if low >= threshold else None
    return Test(sentence, check, bounds=((key, threshold),), threshold=threshold)


def all_of(*tests: Test, sentence: str | None = None) -> Test:
    """Three-valued and: False if any is False, else undecided if any is, else True."""
    def check(m):
        results = [t.holds(m) for t in tests]
        return False if False in results else None if None in results else True
    return Test((sentence if sentence is not None else " and ".join(t.text for t in tests))
                .replace("{", "{{").replace("}", "}}"), check,
                bounds=sum((t.bounds for t in tests), ()))


def any_of(*tests: Test, sentence: str | None = None) -> Test:
    """Three-valued or: True if any is True, else undecided if any is, else False."""
    def check(m):
        results = [t.holds(m) for t in tests]
        return True if True in results else None if None in results else False
    return Test((sentence if sentence is not None else " or ".join(t.text for t in tests))
                .replace("{", "{{").replace("}", "}}"), check,
                bounds=sum((t.bounds for t in tests), ()))


@dataclass(frozen=True)
class Rule:
    """reproduced if ``reproduced`` holds, partly if ``partly`` holds, else not reproduced;
    not reproduced first wherever ``unless`` holds (a measure that could not be taken);
    untestable before anything else wherever ``untestable`` holds; inconclusive wherever
    the test the verdict hangs on is undecided."""

    reproduced: Test
    partly: Test | None = None
    unless: Test | None = None
    untestable: Test | None = None

    def judge(self, measured: Mapping) -> str:
        return self.decide(measured)[0]

    def decide(self, measured: Mapping) -> tuple[str, int | None]:
        """The verdict, and where it is inconclusive the runs that would decide it at the
        observed effect (None where no number of runs would, or it is decided)."""
        if self.untestable is not None and self.untestable.holds(measured):
            return UNTESTABLE, None
        if self.unless is not None:
            u = self.unless.holds(measured)
            if u:
                return NOT_REPRODUCED, None
            if u is None:
                return INCONCLUSIVE, self._runs(self.unless, measured)
        r = self.reproduced.holds(measured)
        if r:
            return REPRODUCED, None
        if r is None:
            return INCONCLUSIVE, self._runs(self.reproduced, measured)
        if self.partly is not None:
            p = self.partly.holds(measured)
            if p:
                return PARTLY, None
            if p is None:
                return INCONCLUSIVE, self._runs(self.partly, measured)
        return NOT_REPRODUCED, None

    @staticmethod
    def _runs(test: Test, measured: Mapping) -> int | None:
        needed = [runs_to_decide(m, t) for m, t in test.undecided(measured)]
        needed = [n for n in needed if n is not None]
        return max(needed) if needed else None

    @property
    def text(self) -> str:
        parts = [f"reproduced if {self.reproduced.text}"]
        if self.partly is not None:
            parts.append(f"partly if {self.partly.text}")
        if self.unless is not None:
            parts.append(f"not reproduced if {self.unless.text}")
        if self.untestable is not None:
            parts.append(f"untestable if {self.untestable.text}")
        interval = any(t is not None and t.bounds
                       for t in (self.reproduced, self.partly, self.unless))
        return ("rule: " + ", ".join(parts)
                + ("; decided on 95% intervals, inconclusive where one straddles its threshold"
                   if interval else ""))


def claim_by_rule(text: str, rule: Rule, measured: Mapping, evidence: str, *,
                  measure: str | None = None, sanity_check: bool = False,
                  role: str | None = None) -> dict:
    """One tested claim whose verdict is ``rule.decide(measured)`` and whose evidence ends
    with the measure and the rule's own sentence. ``measure`` names the entry of
    ``measured`` the claim stands on (its value, interval and n go into the JSON); by
    default the first measure among ``measured``."""
    headline = headline_measure(measured, measure)
    verdict, needed = rule.decide(measured)
    measured_text = f"; measured {describe(headline)}" if headline is not None else ""
    evidence = f"{evidence}{measured_text}; {rule.text}"
    if verdict == INCONCLUSIVE:
        evidence += (f"; about {needed} runs would decide it at the observed effect"
                     if needed else "; no number of runs decides it at the observed effect")
    record = claim(text, verdict, evidence, measure=headline, sanity_check=sanity_check, role=role)
    if verdict == INCONCLUSIVE:
        record["runs_to_decide"] = needed
    return record


def headline_measure(measured: Mapping, key: str | None = None) -> dict | None:
    """The measure a claim stands on: ``measured[key]``, or the first measure among the
    values; None where there is none (the robot experiments' rules, judged on paired
    differences they describe in words; every report experiment's claim has one, a test
    checks the committed JSONs)."""
    if key is not None:
        if not is_measure(measured[key]):
            raise TypeError(f"{key!r} is not a measure of stats.intervals")
        return measured[key]
    for value in measured.values():
        if is_measure(value):
            return value
    return None


def sized(args, *, quick, full):
    """The experiment's size: ``quick`` with --quick (a check that it runs), else
    ``full`` (the committed full-scale run)."""
    return quick if args.quick else full


def sized_arg(args, name: str, *, quick, full, least: int | None = None):
    """A sized count of the command line: ``args.<name>`` where it was given, else the
    :func:`sized` default (``quick`` with --quick, else ``full``); below ``least`` it is
    refused with a ValueError naming the flag (the experiment's statistics need that
    many runs or trials)."""
    value = getattr(args, name)
    if value is None:
        value = sized(args, quick=quick, full=full)
    if least is not None and value < least:
        flag = "--" + name.replace("_", "-")
        raise ValueError(f"{flag} must be at least {least}, got {value}")
    return value
