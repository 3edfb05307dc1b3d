"""Training episodes' inflow: one scenario, or a weighted mix drawn per episode.

`[farm] scenario` (and WakeFarmVecEnv(scenario=...)) is a list of entries joined with ';', each
`NAME_OR_SPEC[@WEIGHT]` (weight 1 when left out):
  constant   the inflow constant for the episode, its wd drawn uniformly in [wd_min, wd_max]
  wander     the simulator's scenario 1: wd wanders within +-10 deg of 270 (the draw unused)
  any other  a simulator scenario spec (wakesteer-sim --scenario syntax, e.g.
             "wd-ramp:260:280:300:3900", "ws-step:10:8:1800,wd-wander:262:278"): the reset carries it
             (sim_control_t.scenario_spec) with the drawn wd, ws and TI as its base; the simulator
             refuses a spec it cannot parse at the first reset, naming it
e.g. "constant@2;wd-wander:260:280;wd-ramp:260:280:300:3900" draws half the episodes constant.
A single entry draws nothing, so a one-scenario run's random sequence is what it was before mixes."""
from __future__ import annotations

from dataclasses import dataclass
from typing import List

SIM_SCENARIO_IDS = {"constant": 0, "wander": 1}  # names the simulator knows by id
MAX_ENTRIES = 16


@dataclass(frozen=True)
class Entry:
    name: str         # "constant", "wander" or the spec itself
    scenario_id: int  # the simulator's id (0 with a spec)
    spec: str         # "" or the spec the reset carries
    weight: float


def parse_mix(text: str) -> List[Entry]:
    """The entries of a scenario string; ValueError with a one-line reason."""
    from wakesteer.bus.protocol import scenario_spec_field
    items = [t.strip() for t in str(text).split(";") if t.strip()]
    if not items:
        raise ValueError(f"scenario {text!r}: empty (e.g. 'constant' or 'constant@2;wd-wander:260:280')")
    if len(items) > MAX_ENTRIES:
        raise ValueError(f"scenario {text!r}: {len(items)} entries, at most {MAX_ENTRIES}")
    out = []
    for item in items:
        name, _, weight_text = item.rpartition("@") if "@" in item else (item, "", "1")
        name = name.strip()
        try:
            weight = float(weight_text)
        except ValueError:
            raise ValueError(f"scenario entry {item!r}: weight {weight_text!r} is not a number") from None
        if not (weight > 0.0 and weight < float("inf")):
            raise ValueError(f"scenario entry {item!r}: the weight must be > 0")
        if name in SIM_SCENARIO_IDS:
            out.append(Entry(name, SIM_SCENARIO_IDS[name], "", weight))
        else:
            scenario_spec_field(name)  # ValueError: too long or not printable
            _check_spec_kinds(name)
            out.append(Entry(name, 0, name, weight))
    return out


SPEC_KINDS = tuple(f"{q}-{k}" for q in ("wd", "ws", "ti") for k in ("step", "ramp", "wander"))


def _check_spec_kinds(spec: str) -> None:
    """The spec's items name kinds the simulator has (its numbers the simulator checks)."""
    if spec.startswith("csv:"):
        return
    for item in (i.strip() for i in spec.split(",")):
        kind = item.split(":", 1)[0]
        if kind != "constant" and kind not in SPEC_KINDS:
            raise ValueError(f"scenario {spec!r}: {item!r} is not constant, wander, csv:PATH or "
                             f"one of {', '.join(SPEC_KINDS)}")


def probabilities(entries: List[Entry]) -> List[float]:
    total = sum(e.weight for e in entries)
    return [e.weight / total for e in entries]
