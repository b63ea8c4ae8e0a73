"""Thruster faults: a thruster that loses effectiveness, fails, sticks or gains a bias.

A fault acts on one thruster from ``start`` (s, plant time) until ``end`` (default: the
end of the run): while it is active the thruster delivers

    thrust = gain * act + offset   (N)

instead of its lagging thrust ``act`` (the first-order lag of the MJCF's ``filterexact``
actuator keeps following the set-points; the fault sits between the motor and the water):

=========== ========================== ====== ======
kind        meaning                    gain   offset
=========== ========================== ====== ======
``loss``    loss of effectiveness v    v      0
``failure`` no thrust                  0      0
``stuck``   stuck at v newtons         0      v
``bias``    a thrust bias of v newtons 1      v
=========== ========================== ====== ======

On the MuJoCo plants the fault is written into the plant's own model (its actuator's
``gainprm[0]`` and, through an affine bias, ``biasprm[0]``) at the step it begins, so that
MuJoCo's own actuator forces carry it; the 4-DOF model's kernel applies the same numbers to
its thrust. Text form (``helix.py --thruster-fault``, campaign factors)::

    NAME=KIND[:VALUE]@T0[-T1]     e.g.  t5=failure@20   t3=loss:0.5@10-30   t1=stuck:12@0

**Fault-aware allocation.** By default the allocation does not know about the fault: it
keeps commanding the thruster as if it were healthy. With ``aware`` it allocates over
the thrusters as they are: thrust u delivers diag(g) u + b, so the wrench w is reached by
allocating w - B b over the columns g_i b_i. Scaling a column by g_i > 0 leaves the
hyperplanes spanned by m - 1 columns where they were, and a column with g_i = 0 removes
facets without adding any: every facet normal of the faulted attainable set is orthogonal
to m - 1 independent columns of the healthy B, so it is among the healthy set's normals
(:mod:`armftc.engine.allocation`), and the support offsets over those normals, recomputed
with the scaled columns, describe the faulted set exactly (the extra normals give
supporting, redundant half-spaces). So the allocation keeps its normals and recomputes its
offsets when a fault begins or ends; a failed or stuck thruster (g = 0) gets u = 0 exactly.
The remaining thrusters must still span the allocated axes: checked when the faults are
set, with every fault of gain 0 active at once.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np

__all__ = ["ThrusterFault", "KINDS", "parse_fault", "fault_table", "check_aware"]

#: the kinds of fault and whether each takes a value
KINDS = {"loss": True, "failure": False, "stuck": True, "bias": True}

_FLOAT = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_TIME = r"(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_TEXT = re.compile(rf"^(?P<name>[^=@:\s]+)=(?P<kind>[a-z]+)(?::(?P<value>{_FLOAT}))?"
                   rf"@(?P<t0>{_TIME})(?:-(?P<t1>{_TIME}|inf))?$")
_FORMAT = "NAME=KIND[:VALUE]@T0[-T1] (KIND one of loss:V, failure, stuck:V, bias:V)"


@dataclasses.dataclass(frozen=True)
class ThrusterFault:
    """One thruster's fault (module docstring): the thruster's actuator name in the MJCF,
    the kind, its value (loss: the remaining effectiveness in [0, 1]; stuck: the thrust, N;
    bias: the added thrust, N; failure: none), and the plant times it starts and ends."""

    thruster: str
    kind: str
    value: float | None = None
    start: float = 0.0
    end: float = math.inf

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"thruster fault: unknown kind {self.kind!r}; expected one of "
                             f"{', '.join(KINDS)}")
        if not isinstance(self.thruster, str) or not self.thruster:
            raise ValueError(f"thruster fault: expected a thruster name, got {self.thruster!r}")
        if KINDS[self.kind]:
            if self.value is None:
                raise ValueError(f"thruster fault {self.thruster}: {self.kind} needs a value "
                                 f"({self.kind}:VALUE)")
            v = float(self.value)
            if not math.isfinite(v):
                raise ValueError(f"thruster fault {self.thruster}: the value must be finite, "
                                 f"got {self.value!r}")
            if self.kind == "loss" and not 0.0 <= v <= 1.0:
                raise ValueError(f"thruster fault {self.thruster}: loss of effectiveness must "
                                 f"be in [0, 1] (the share of thrust left), got {v}")
            object.__setattr__(self, "value", v)
        elif self.value is not None:
            raise ValueError(f"thruster fault {self.thruster}: failure takes no value")
        t0, t1 = float(self.start), float(self.end)
        if not (math.isfinite(t0) and t0 >= 0.0):
            raise ValueError(f"thruster fault {self.thruster}: the start must be a time >= 0 s, "
                             f"got {self.start!r}")
        if not t1 > t0:
            raise ValueError(f"thruster fault {self.thruster}: the end ({t1} s) must come after "
                             f"the start ({t0} s)")
        object.__setattr__(self, "start", t0)
        object.__setattr__(self, "end", t1)

    @property
    def gain(self) -> float:
        return {"loss": self.value, "bias": 1.0}.get(self.kind, 0.0)

    @property
    def offset(self) -> float:
        return self.value if self.kind in ("stuck", "bias") else 0.0

    def __str__(self) -> str:
        value = "" if self.value is None else f":{self.value:g}"
        end = "" if math.isinf(self.end) else f"-{self.end:g}"
        return f"{self.thruster}={self.kind}{value}@{self.start:g}{end}"

    def describe(self) -> str:
        """One phrase for an outcome line: "t5 failed from 20 s", "t3 at 50 % effectiveness from
        10 s to 30 s"."""
        if self.kind == "failure":
            what = "failed"
        elif self.kind == "loss":
            what = f"at {100 * self.value:g} % effectiveness"
        elif self.kind == "stuck":
            what = f"stuck at {self.value:g} N"
        else:
            what = f"biased by {self.value:+g} N"
        when = (f"from {self.start:g} s" if math.isinf(self.end)
                else f"from {self.start:g} s to {self.end:g} s")
        return f"{self.thruster} {what} {when}"


def parse_fault(text: str) -> ThrusterFault:
    """The fault of ``NAME=KIND[:VALUE]@T0[-T1]``; ValueError with the expected form."""
    m = _TEXT.match(str(text).strip())
    if m is None:
        raise ValueError(f"thruster fault {text!r}: expected {_FORMAT}")
    value = m["value"]
    t1 = m["t1"]
    return ThrusterFault(m["name"], m["kind"], None if value is None else float(value),
                         float(m["t0"]), math.inf if t1 in (None, "inf") else float(t1))


def as_faults(faults) -> tuple[ThrusterFault, ...]:
    """A tuple of ThrusterFault from faults or their text forms (None: none)."""
    if faults is None:
        return ()
    if isinstance(faults, (str, ThrusterFault)):
        faults = (faults,)
    return tuple(f if isinstance(f, ThrusterFault) else parse_fault(f) for f in faults)


def fault_table(faults, thrusters, gain0=None) -> np.ndarray:
    """The kernels' table ``ft`` (FT_SIZE, n) (armftc.engine.layout FT_*) of ``faults`` on
    ``thrusters`` (armftc.vehicles.actuators.Thrusters): each thruster at most one fault, a
    stuck thrust within the thruster's limits; ``gain0`` (n,) the model's healthy actuator
    gains (default 1). Raises ValueError naming the thrusters on bad input."""
    from armftc.engine import layout as Y
    faults = as_faults(faults)
    n = thrusters.n
    ft = np.zeros((Y.FT_SIZE, n))
    ft[Y.FT_GAIN] = 1.0
    ft[Y.FT_T0] = math.inf
    ft[Y.FT_T1] = math.inf
    ft[Y.FT_GAIN0] = 1.0 if gain0 is None else np.asarray(gain0, dtype=float)
    ft[Y.FT_G] = 1.0
    seen = set()
    for f in faults:
        if f.thruster not in thrusters.names:
            raise ValueError(f"thruster fault {f}: no thruster {f.thruster!r}; the thrusters "
                             f"are {', '.join(thrusters.names)}")
        if f.thruster in seen:
            raise ValueError(f"thruster fault {f}: thruster {f.thruster} has two faults; give "
                             f"each thruster at most one")
        seen.add(f.thruster)
        i = thrusters.names.index(f.thruster)
        if f.kind == "stuck" and not thrusters.lo[i] <= f.value <= thrusters.hi[i]:
            raise ValueError(f"thruster fault {f}: a stuck thrust must be within the "
                             f"thruster's limits [{thrusters.lo[i]:g}, {thrusters.hi[i]:g}] N")
        ft[Y.FT_GAIN, i] = f.gain
        ft[Y.FT_OFFSET, i] = f.offset
        ft[Y.FT_T0, i] = f.start
        ft[Y.FT_T1, i] = f.end
    return ft


def check_aware(faults, thrusters) -> None:
    """ValueError unless the thrusters left when every fault of gain 0 is active at once
    still span the axes the allocation serves (its matrix keeps full row rank)."""
    faults = as_faults(faults)
    dead = [thrusters.names.index(f.thruster) for f in faults if f.gain == 0.0]
    alive = [i for i in range(thrusters.n) if i not in dead]
    B = thrusters.allocation.B
    rank = np.linalg.matrix_rank(B[:, alive]) if alive else 0
    if rank < B.shape[0]:
        names = ", ".join(thrusters.names[i] for i in dead)
        raise ValueError(f"fault-aware allocation: without {names} the thrusters span only "
                         f"{rank} of the {B.shape[0]} allocated axes; use the unaware "
                         f"allocation for these faults")
