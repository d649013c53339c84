"""The named structural alternatives of the model-form study: how the rigid loads hang, and the base.

Each alternative is a rule applied to the default scenario, written as scenario changes (parameters,
initial offsets), with the argument for it from what the paper states.  The suspension rules act through
two parameters of the rigid loads (docs/model-form.md):

* ``hang_offset`` h: a rigid load's centre of mass hangs ``D + h·r`` below the hook, D the lumped mass's
  depth (``hang_depth``), r the load's half height (the sphere's radius R, half the box's height c/2); the
  sphere's rope is ``D + (h − 1)R`` long in the model itself;
* ``sling_length`` ℓ of the box's four slings, from the hook to its top corners:
  ``ℓ = √((D + (h − 1)c/2)² + (a/2)² + (b/2)²)`` (:func:`cranegen.study.cycle.hang_depth.sling_reach`),
  or a length of its own where the rule says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ...errors import UserError, did_you_mean
from ..cycle.hang_depth import BOX_SIZES, sling_reach


@dataclass(frozen=True)
class Alternative:
    """One structural alternative: its name, what it says, why, and how it changes the default scenario.

    ``offset`` is the rigid loads' ``hang_offset``; ``slings`` how the box's sling length follows
    (``"reach"``: to the top corners at that offset, ``"rope"``: as long as the lumped rope); ``yaw_deg``
    turns the rigid loads about the vertical from their start (deg); ``support_scale`` multiplies every
    support's stiffness, ``rope_scale`` the rope's and the slings' (their damping by the square root, so
    each keeps its damping ratio).  A candidate that changes the lumped mass's own run has its lumped row
    fitted again before the rigid loads are compared; a *probe* (``candidate=False``) is not a candidate
    default but evidence of what a mechanism does to the deviations, and is never refitted.
    """

    name: str
    title: str
    argument: str
    offset: float = 0.0
    slings: str = "reach"
    yaw_deg: float = 0.0
    support_scale: float = 1.0
    rope_scale: float = 1.0
    candidate: bool = True
    changes_lumped: bool = field(init=False)

    def __post_init__(self):
        object.__setattr__(self, "changes_lumped", self.support_scale != 1.0 or self.rope_scale != 1.0)

    @property
    def refit(self) -> bool:
        """Whether the lumped row is fitted again first: a candidate that changes the lumped mass's run."""
        return self.candidate and self.changes_lumped

    def scenario_changes(self, defaults: dict) -> dict:
        """The scenario changes (TOML layout) that realise this alternative on a machine whose parameters
        (SI defaults by name, every variant's) are ``defaults``."""
        D = defaults["hang_depth"]
        a, b, c = (defaults[n] for n in BOX_SIZES)
        parameters = {"hang_offset": self.offset}
        parameters["sling_length"] = D if self.slings == "rope" else sling_reach(D, a, b, c, self.offset)
        for name, value in defaults.items():
            # a stiffer element of the same build: stiffness × s, damping × √s, so it keeps its damping ratio
            for scale, stiff, damp in ((self.support_scale, ("_kz", "_kxy"), ("_cz", "_cxy")),
                                       (self.rope_scale, ("_EA",), ("rope_damping", "sling_damping"))):
                if scale != 1.0 and name.endswith(stiff):
                    parameters[name] = value * scale
                elif scale != 1.0 and name.endswith(damp):
                    parameters[name] = value * math.sqrt(scale)
        out: dict = {"parameters": parameters}
        if self.yaw_deg:
            out["initial"] = {"load_psi": {"offset": math.radians(self.yaw_deg), "velocity": 0.0}}
        return out


#: the default's structure (``hang_offset`` = 0 in the calibrated model): the paper's Discussion decided it
#: against the one chosen first, ``top-at-lumped`` (docs/model-form.md says how)
DEFAULT = "same-centre"

ALTERNATIVES: tuple[Alternative, ...] = (
    Alternative("top-at-lumped", "the load's top where the lumped mass is (chosen first, before the comparison)",
                "one crane and one rigging: the lumped mass is the load idealised as a point at the end of its "
                "suspension, and a body of finite size hangs below that point; the paper's initial position is "
                "the end of the suspension in all three models (the sphere's rope as long as the lumped rope, "
                "the box's top face centred at the lumped mass's depth)", offset=1.0),
    Alternative("same-centre", "the centres of mass equally deep (the spec's reading; the default)",
                "the paper's initial position read as every load's centre of mass: the three are compared as "
                "pendulums of one depth; the sphere's rope is shorter by R, the box's top face c/2 higher",
                offset=0.0),
    Alternative("bottom-at-lumped", "the load's lowest point where the lumped mass is",
                "the loads set down on one floor: the position is where the load's underside is, so the rigid "
                "loads hang higher than the lumped mass by their half height", offset=-1.0),
    Alternative("same-rope-length", "every suspension as long as the lumped rope",
                "the same rope for every model: the sphere's rope and each of the box's slings as long as the "
                "lumped rope (the box's top corners at the slings' reach, so its centre hangs deeper still)",
                offset=1.0, slings="rope"),
    Alternative("top-at-lumped-turned", "the default, the rigid loads turned 90° about the vertical",
                "the paper's ψ = 90° at the start read in the other sense: the box's long side across the "
                "boom instead of along it (the sphere is unchanged by a yaw)", offset=1.0, yaw_deg=-90.0),
    Alternative("top-at-lumped-stiff-base", "the default on a base ten times stiffer",
                "the supports' stiffnesses are assumed (docs/spec.md §3); a base ten times stiffer shows what of "
                "the deviations, and of their dependence on the load mass, the base's own motion carries",
                offset=1.0, support_scale=10.0),
    # probes: not candidates, evidence of what moves the deviations and their dependence on the mass
    Alternative("probe-stiff-ropes", "probe: the default with ropes and slings ten times stiffer",
                "the ropes' and slings' axial modes (the lumped rope: 13 Hz at 1000 kg, 9.3 Hz at 2000 kg) depend on the load "
                "mass; ten times stiffer, they leave the drives' band", offset=1.0, rope_scale=10.0, candidate=False),
    Alternative("probe-stiff-base", "probe: the default on a base ten times stiffer, not refitted",
                "the base's own motion, whose share grows with the load mass, without refitting the lumped row",
                offset=1.0, support_scale=10.0, candidate=False),
    Alternative("probe-offset-half", "probe: halfway between the centres level and the tops level (h = 0.5)",
                "a point between two rules, to see whether the deviations move smoothly with the hang", offset=0.5, candidate=False),
    Alternative("probe-offset-minus-half", "probe: halfway between the centres level and the bottoms level "
                "(h = -0.5)", "as above, on the other side", offset=-0.5, candidate=False),
)


def by_name(names: str | None) -> tuple[Alternative, ...]:
    """The alternatives a comma-separated list names (None: all, in :data:`ALTERNATIVES`' order)."""
    if not names:
        return ALTERNATIVES
    known = {a.name: a for a in ALTERNATIVES}
    out = []
    for name in (n.strip() for n in names.split(",")):
        if name not in known:
            raise UserError(f"model-form: --alternatives: unknown alternative {name!r}"
                            f"{did_you_mean(name, known)} (allowed: {', '.join(known)})")
        if known[name] not in out:
            out.append(known[name])
    return tuple(out)
