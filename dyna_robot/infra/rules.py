"""A claim's verdict rule, written once: the rule computes the verdict from the measured
numbers and states itself in the evidence, from the same definition.

A ``Test`` is one condition: a sentence with ``{name}`` fields for its thresholds, a
function of the measured values and those thresholds, and the thresholds themselves, so a
number appears once and the sentence cannot say another::

    within = Test("every ratio is within 1 +- {tol}",
                  lambda m, tol: all(abs(r - 1) <= tol for r in m["ratios"]), tol=0.25)

A ``Rule`` orders tests: "untestable" first where the measure cannot decide
(``untestable``: every setting ties, or the source cannot be read), then "not reproduced"
where a precondition fails (``unless``), then "reproduced" if its test holds, then
"partly" if its test holds, else "not reproduced". ``Rule.judge(measured)`` gives the verdict and ``Rule.text`` the rule
sentence that goes into the claim's evidence (``claim_by_rule``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping

from .experiment import NOT_REPRODUCED, PARTLY, REPRODUCED, UNTESTABLE, claim


@dataclass(frozen=True)
class Test:
    """One condition on the measured values: ``check(measured, **params)``."""

    __test__ = False  # a condition, not a pytest test class

    sentence: str
    check: Callable[..., bool]
    params: dict = field(default_factory=dict)

    def __init__(self, sentence: str, check: Callable[..., bool], **params):
        object.__setattr__(self, "sentence", sentence)
        object.__setattr__(self, "check", check)
        object.__setattr__(self, "params", dict(params))
        self.text  # a sentence naming a threshold it is not given fails here, at definition

    @property
    def text(self) -> str:
        return self.sentence.format(**self.params)

    def holds(self, measured: Mapping) -> bool:
        return bool(self.check(measured, **self.params))


@dataclass(frozen=True)
class Rule:
    """reproduced if ``reproduced`` holds, partly if ``partly`` holds, else not reproduced;
    not reproduced first wherever ``unless`` holds (a measure that could not be taken);
    untestable before anything else wherever ``untestable`` holds."""

    reproduced: Test
    partly: Test | None = None
    unless: Test | None = None
    untestable: Test | None = None

    def judge(self, measured: Mapping) -> str:
        if self.untestable is not None and self.untestable.holds(measured):
            return UNTESTABLE
        if self.unless is not None and self.unless.holds(measured):
            return NOT_REPRODUCED
        if self.reproduced.holds(measured):
            return REPRODUCED
        if self.partly is not None and self.partly.holds(measured):
            return PARTLY
        return NOT_REPRODUCED

    @property
    def text(self) -> str:
        parts = [f"reproduced if {self.reproduced.text}"]
        if self.partly is not None:
            parts.append(f"partly if {self.partly.text}")
        if self.unless is not None:
            parts.append(f"not reproduced if {self.unless.text}")
        if self.untestable is not None:
            parts.append(f"untestable if {self.untestable.text}")
        return "rule: " + ", ".join(parts)


def claim_by_rule(text: str, rule: Rule, measured: Mapping, evidence: str, *,
                  sanity_check: bool = False) -> dict:
    """One tested claim whose verdict is ``rule.judge(measured)`` and whose evidence ends
    with the rule's own sentence."""
    return claim(text, rule.judge(measured), f"{evidence}; {rule.text}", sanity_check=sanity_check)


def sized(args, *, quick, full):
    """The experiment's size: ``quick`` with --quick (a check that it runs), else
    ``full`` (the committed full-scale run)."""
    return quick if args.quick else full
