"""What a data set is made with: :class:`DatasetOptions`, checked once (ValueError naming the option)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from ellipgrasp._validate import require_positive_float, require_positive_int, require_seed
from ellipgrasp.choices import CONE_NAMES, PRESETS

#: Methods that may label a subsample beside the ellipsoid method (``also``).
ALSO_METHODS = ("exact", "sound", "polyhedral")
GRIPPERS = ("fingertips", "parallel")
SAMPLERS = ("antipodal", "surface")
#: What the ellipsoid method computes: every value, or the verdict and d_min (early rejection).
VALUES = ("all", "dmin")


@dataclass(frozen=True)
class DatasetOptions:
    """How each object's grasps are made and labelled.

    per_object : grasps kept per object (all sampled ones, or the planner's top ones with ``plan``).
    gripper : ``"fingertips"`` (``fingers`` hard point contacts; ``fingers`` is ignored otherwise)
        or ``"parallel"`` (a parallel jaw with soft pads of torsional friction ``torsion``, length
        units, opening ``max_width``; None: the object's largest extent).
    sampler : fingertip candidates, ``"antipodal"`` (an antipodal pair plus surface points; mostly
        force closure) or ``"surface"`` (area-weighted surface points).
    friction, max_force, min_force : every contact's friction coefficient and normal-force bounds [N].
    preset, cone : the ellipsoid method's options (its paper model by default).
    values : ``"all"`` (verdict, d_min, d1, d2 and the exact distance) or ``"dmin"`` (the verdict
        and d_min by early rejection, several times faster: d_min is exact for force-closure grasps
        and the first rejecting combination's value otherwise; d1, d2 and distance are null).
    plan, plan_rounds : keep the planner's top ``per_object`` grasps after exactly ``plan_rounds``
        refinement rounds (no time budget, so the rows do not depend on the machine's speed).
    also, also_share : label a seeded subsample (this share of each object's rows, at least one)
        also by these methods (``"exact"``, ``"sound"``, ``"polyhedral"``).
    chunk : most sampled grasps per task (a larger object is split into chunks of its own seeds).
    seed : the run's seed; each object's (and chunk's) seed derives from it and the object's id.
    """

    per_object: int = 100
    fingers: int = 4
    gripper: str = "fingertips"
    sampler: str = "antipodal"
    friction: float = 0.5
    max_force: float = 5.0
    min_force: float = 0.0
    max_width: float | None = None
    torsion: float = 0.005
    preset: str | None = None
    cone: str | None = None
    values: str = "all"
    plan: bool = False
    plan_rounds: int = 20
    also: tuple[str, ...] = ()
    also_share: float = 0.1
    chunk: int = 20_000
    seed: int = 0

    def __post_init__(self) -> None:
        _choice(self.gripper, GRIPPERS, "gripper")
        _choice(self.sampler, SAMPLERS, "sampler")
        _choice(self.values, VALUES, "values")
        if self.preset is not None:
            _choice(self.preset, PRESETS, "preset")
        if self.cone is not None:
            _choice(self.cone, CONE_NAMES, "cone")
            if self.preset is not None:
                raise ValueError(f"cone: preset {self.preset!r} sets the cone model; give either preset or cone.")
        also = (self.also,) if isinstance(self.also, str) else tuple(self.also)
        for method in also:
            _choice(method, ALSO_METHODS, "also")
        if not float(self.min_force) >= 0.0 or not float(self.min_force) < float(self.max_force):
            raise ValueError(f"min_force must be >= 0 and below max_force ({self.max_force!r}); got {self.min_force!r}.")
        if self.plan and float(self.min_force) > 0.0:
            raise ValueError("min_force must be 0 with plan: the planners search with min_force 0 (sample instead).")
        if not 0.0 < float(self.also_share) <= 1.0:
            raise ValueError(f"also_share must be a share in (0, 1]; got {self.also_share!r}.")
        if not float(self.torsion) >= 0.0 or float(self.torsion) == float("inf"):
            raise ValueError(f"torsion must be a finite number >= 0 (length units); got {self.torsion!r}.")
        checked: dict[str, Any] = {
            "per_object": require_positive_int(self.per_object, "per_object"),
            "fingers": require_positive_int(self.fingers, "fingers", minimum=2),
            "friction": require_positive_float(self.friction, "friction"),
            "max_force": require_positive_float(self.max_force, "max_force"),
            "min_force": float(self.min_force), "torsion": float(self.torsion),
            "max_width": None if self.max_width is None else require_positive_float(self.max_width, "max_width", "length"),
            "plan_rounds": require_positive_int(self.plan_rounds, "plan_rounds"),
            "also": tuple(dict.fromkeys(also)), "also_share": float(self.also_share),
            "chunk": require_positive_int(self.chunk, "chunk", minimum=64),
            "seed": require_seed(self.seed), "plan": bool(self.plan),
        }
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    def ellipsoid_options(self) -> dict[str, Any]:
        """The options given to ``evaluate(grasp, "ellipsoid", ...)``."""
        chosen = {key: value for key, value in (("preset", self.preset), ("cone", self.cone)) if value is not None}
        return {**chosen, "early_rejection": True} if self.values == "dmin" else chosen

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON values of every option (for the manifest)."""
        out = asdict(self)
        out["also"] = list(self.also)
        return out


def _choice(value: Any, allowed: tuple[str, ...], name: str) -> None:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(repr(a) for a in allowed)}; got {value!r}.")
