"""Turbulence fields: which ids a training may draw, which are kept for model selection and which
for measurement.

The simulator makes an episode's turbulence box from its field id alone (sim_control_t.field), so
a field is a reproducible resource like a data set's sample: a policy selected on a field or
trained on it cannot be measured on it. The ids are split once, here:

    test        0 .. 499      the benchmark and every published figure; never trained or selected on
    validation  500 .. 999    model selection, design choices, the training's periodic evaluation
    training    1000 and up   what trainings draw from (farm.training_fields)

`tools/wakesteer eval --seed S` without --field runs field S (the seed's own), so an evaluation's
default seeds 1, 2, 3 are test fields.
"""
from __future__ import annotations

from typing import Iterable, List

TEST = range(0, 500)
VALIDATION = range(500, 1000)
TRAINING_MIN = 1000
FIELD_MAX = 2**31 - 1  # ids are int64 on the wire; the simulator takes any, the split stops here

DEFAULT_TRAINING = "1000-1015"   # 16 fields: the simulator's idle-field cache (16) holds them all
DEFAULT_VALIDATION = "500-502"   # a training's periodic evaluation and `reproduce --select-seeds`
DEFAULT_TEST_N = 20              # the benchmark's fields per scenario (the wander: twice as many)


def parse(text) -> List[int]:
    """Field ids from "1000-1015,2000" (ranges inclusive), an int or a list of ints; ValueError
    naming the bad item. Duplicates are kept once, in first-seen order."""
    if isinstance(text, int):
        items: Iterable = [text]
    elif isinstance(text, (list, tuple, range)):
        items = list(text)
    else:
        items = [p.strip() for p in str(text).split(",") if p.strip()]
    out: List[int] = []
    for item in items:
        if isinstance(item, int):
            lo = hi = item
        else:
            a, sep, b = str(item).partition("-")
            try:
                lo, hi = (int(a), int(b)) if sep else (int(a), int(a))
            except ValueError:
                raise ValueError(f"field ids: {item!r} is neither an id nor a range A-B") from None
        if not 0 <= lo <= hi <= FIELD_MAX:
            raise ValueError(f"field ids: {item!r} is not within 0 .. {FIELD_MAX} (A <= B)")
        if hi - lo >= 1_000_000:
            raise ValueError(f"field ids: {item!r} names more than a million fields")
        out += [f for f in range(lo, hi + 1) if f not in out]
    if not out:
        raise ValueError("field ids: none given")
    return out


def role(field: int) -> str:
    """'test', 'validation' or 'training'."""
    if field in TEST:
        return "test"
    if field in VALIDATION:
        return "validation"
    return "training"


def check_training(fields: Iterable[int], what: str = "farm.training_fields") -> List[int]:
    """The ids if every one may be trained on; ValueError naming the first reserved one."""
    fields = list(fields)
    for f in fields:
        if role(f) != "training":
            raise ValueError(f"{what}: field {f} is a {role(f)} field (ids {TEST.start}-{VALIDATION.stop - 1} are "
                             f"reserved for validation and test); train on ids >= {TRAINING_MIN}")
    return fields


def check_selection(fields: Iterable[int], what: str = "--select-seeds") -> List[int]:
    """The ids if none is a test field (selection runs on validation fields, or training ones);
    ValueError naming the first test field."""
    fields = list(fields)
    for f in fields:
        if role(f) == "test":
            raise ValueError(f"{what}: field {f} is a test field (ids {TEST.start}-{TEST.stop - 1}): select on "
                             f"validation fields ({VALIDATION.start}-{VALIDATION.stop - 1})")
    return fields


def test_fields(n: int = DEFAULT_TEST_N) -> List[int]:
    """The first n test fields, from 1 (field 0 is left to tests and examples)."""
    if not 1 <= n < TEST.stop:
        raise ValueError(f"test fields: 1 .. {TEST.stop - 1} of them")
    return list(range(1, n + 1))
