"""Grow a `VineModel` from settings and a seed: trunk and cordon arms, spurs, canes, nodes.

The vine stands in the row frame (x across the row, y along it, z up from the ground). Growth is
a seeded random process: one `numpy.random.Generator` drawn in a fixed order, so a seed gives the
same vine, byte for byte, on every machine.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from prunebot.errors import InvalidInputError
from prunebot.geometry import polyline_arc_lengths
from prunebot.sim.vine_model import (
    Cane,
    Cordon,
    FloatArray,
    Habit,
    Node,
    ParentKind,
    Post,
    Trellis,
    Tube,
    VineModel,
    Wire,
)
from prunebot.sim.vine_settings import (
    CaneSettings,
    CordonSettings,
    NodeSettings,
    SpurSettings,
    TrellisSettings,
    VineGrowthSettings,
)

logger = logging.getLogger(__name__)

UP = np.array([0.0, 0.0, 1.0])
DOWN = -UP

MAX_SEED = 2**63 - 1


def check_seed(seed: object) -> int:
    """`seed` as an int in [0, 2**63 - 1]; InvalidInputError otherwise."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise InvalidInputError(f"seed must be an integer, got {seed!r}")
    if not 0 <= int(seed) <= MAX_SEED:
        raise InvalidInputError(f"seed must lie in [0, 2**63 - 1], got {seed}")
    return int(seed)


def _uniform(rng: np.random.Generator, pair: tuple[float, float]) -> float:
    return float(rng.uniform(pair[0], pair[1])) if pair[1] > pair[0] else float(pair[0])


def _unit(v: FloatArray) -> FloatArray:
    return np.asarray(v / np.linalg.norm(v), dtype=np.float64)


@dataclass(frozen=True)
class SmoothNoise:
    """A smooth random function of arc length: a sum of three sines, values in about [-1, 1]."""

    wavelengths_m: tuple[float, float, float]
    phases: tuple[float, float, float]
    weights: tuple[float, float, float] = (0.6, 0.3, 0.15)

    @classmethod
    def draw(cls, rng: np.random.Generator, *, shortest_m: float, longest_m: float) -> SmoothNoise:
        """Random wavelengths in [shortest, longest] and random phases."""
        lengths = rng.uniform(shortest_m, longest_m, size=3)
        lengths.sort()
        phases = rng.uniform(0.0, 2.0 * math.pi, size=3)
        return cls(
            (float(lengths[2]), float(lengths[1]), float(lengths[0])),
            (float(phases[0]), float(phases[1]), float(phases[2])),
        )

    def __call__(self, s: FloatArray) -> FloatArray:
        """Evaluate at arc lengths `s` [m]."""
        total = np.zeros_like(s)
        for wavelength, phase, weight in zip(
            self.wavelengths_m, self.phases, self.weights, strict=True
        ):
            total += weight * np.sin(2.0 * math.pi * s / wavelength + phase)
        return np.asarray(total / sum(self.weights), dtype=np.float64)


class _Ids:
    def __init__(self) -> None:
        self.next = 1

    def take(self) -> int:
        value = self.next
        self.next += 1
        return value


def grow_vine(settings: VineGrowthSettings, *, seed: int, with_nodes: bool = True) -> VineModel:
    """Grow one vine (see the module docstring).

    `with_nodes=False` skips the nodes (and the laterals, which grow from nodes): a cheaper
    vine for the rows in the background.
    """
    seed = check_seed(seed)
    rng = np.random.default_rng(seed)
    age = _uniform(rng, settings.cordon.age_years)
    trellis = build_trellis(settings.trellis)
    ids = _Ids()
    cordons = [
        _grow_cordon(rng, settings, age=age, arm=arm, cordon_id=ids.take())
        for arm in range(settings.cordon.count)
    ]
    canes: list[Cane] = []
    for cordon in cordons:
        for spur_index, spur in enumerate(cordon.spurs):
            canes += _canes_on_spur(rng, settings, cordon, spur_index, spur, ids)
    canes = canes[: settings.canes.max_canes]
    if not with_nodes:
        return VineModel(
            seed=seed,
            age_years=round(age, 4),
            trellis=trellis,
            cordons=tuple(cordons),
            canes=tuple(canes),
            nodes=(),
        )
    node_plan = {cane.id: _node_positions(rng, settings.nodes, cane.tube) for cane in canes}
    laterals: list[Cane] = []
    for cane in canes:
        lateral = _maybe_lateral(rng, settings.canes, cane, node_plan[cane.id], ids)
        if lateral is not None and len(canes) + len(laterals) < settings.canes.max_canes:
            laterals.append(lateral)
            node_plan[lateral.id] = _node_positions(rng, settings.nodes, lateral.tube)
    canes += laterals
    nodes = _make_nodes(rng, settings.nodes, canes, node_plan, ids)
    logger.debug(
        "vine %d: age %.1f years, %d cordons, %d canes, %d nodes",
        seed,
        age,
        len(cordons),
        len(canes),
        len(nodes),
    )
    return VineModel(
        seed=seed,
        age_years=round(age, 4),
        trellis=trellis,
        cordons=tuple(cordons),
        canes=tuple(canes),
        nodes=tuple(nodes),
    )


# --- trellis -----------------------------------------------------------------------------------


def build_trellis(settings: TrellisSettings) -> Trellis:
    """Posts every `post_spacing_m` along the row, the cordon wire and the catch-wire pairs.

    With `wires` off, the posts alone.
    """
    half = settings.row_length_m / 2.0
    first = settings.post_offset_m - settings.post_spacing_m * math.floor(
        (settings.post_offset_m + half) / settings.post_spacing_m
    )
    posts = []
    y = first
    while y <= half:
        posts.append(Post(0.0, round(y, 6), settings.post_width_m, settings.post_height_m))
        y += settings.post_spacing_m
    if not settings.wires:
        return Trellis(tuple(posts), ())
    h = settings.cordon_wire_height_m
    d = settings.wire_diameter_m
    wires = [Wire(name="cordon", x_m=0.0, z_m=h, y0_m=-half, y1_m=half, diameter_m=d)]
    for k, above in enumerate(settings.catch_wire_heights_m):
        for side, x in (("near", -1.0), ("far", 1.0)):
            x_m = x * settings.catch_wire_pair_spacing_m / 2.0
            wires.append(
                Wire(
                    name=f"catch_{k + 1}_{side}",
                    x_m=x_m,
                    z_m=h + above,
                    y0_m=-half,
                    y1_m=half,
                    diameter_m=d,
                )
            )
    return Trellis(tuple(posts), tuple(wires))


# --- cordons -----------------------------------------------------------------------------------


def _age_fraction(settings: CordonSettings, age: float) -> float:
    low, high = settings.age_years
    return 0.5 if high <= low else float(np.clip((age - low) / (high - low), 0.0, 1.0))


def _grow_cordon(
    rng: np.random.Generator, settings: VineGrowthSettings, *, age: float, arm: int, cordon_id: int
) -> Cordon:
    """One arm along the wire (arm 0 rises from the ground as the trunk first)."""
    cs = settings.cordon
    f = _age_fraction(cs, age)
    radius = (cs.diameter_young_m + f * (cs.diameter_old_m - cs.diameter_young_m)) / 2.0
    wander = cs.tortuosity_young_m + f * (cs.tortuosity_old_m - cs.tortuosity_young_m)
    side = -1.0 if arm == 0 else 1.0
    head_z = settings.trellis.cordon_wire_height_m + 0.5 * radius
    bend = max(2.5 * radius, 0.06)
    length = _uniform(rng, cs.arm_length_m)
    step = 0.01
    s_arm = np.arange(0.0, length + 1e-9, step)
    nx = SmoothNoise.draw(rng, shortest_m=0.08, longest_m=0.45)
    nz = SmoothNoise.draw(rng, shortest_m=0.08, longest_m=0.35)
    ramp = np.clip(s_arm / 0.12, 0.0, 1.0)
    tie_spacing = _uniform(rng, (0.25, 0.4))
    sag = cs.sag_m * (1.0 - np.cos(2.0 * math.pi * s_arm / tie_spacing)) / 2.0
    arm_points = np.stack(
        (
            wander * nx(s_arm) * ramp,
            side * (bend + s_arm),
            head_z + 0.5 * wander * nz(s_arm) * ramp - sag * ramp,
        ),
        axis=1,
    )
    start = _trunk_points(rng, cs, head_z=head_z, bend=bend, side=side, wander=wander)
    if arm != 0:
        # The second arm leaves the head on the other side: a short curve out of the trunk top.
        start = _head_branch(head_z=head_z, bend=bend, side=side)
    points = np.concatenate((start, arm_points), axis=0)
    trunk_len = float(np.linalg.norm(np.diff(start, axis=0), axis=1).sum())
    spur_s_arm = _spur_positions(rng, settings.spurs, length)
    s_all = polyline_arc_lengths(points)
    radii = _cordon_radii(
        rng, cs, s_all, radius=radius, trunk_len=trunk_len, trunk=arm == 0, length=length
    )
    spur_s = [trunk_len + s for s in spur_s_arm]
    for s in spur_s:  # old pruning wounds swell the cordon around each spur
        radii *= 1.0 + 0.22 * np.exp(-(((s_all - s) / 0.025) ** 2))
    tube = Tube(points, radii)
    spurs = tuple(_grow_spur(rng, settings.spurs, tube, s) for s in spur_s)
    return Cordon(cordon_id, tube, spurs, tuple(round(s, 7) for s in spur_s))


def _trunk_points(
    rng: np.random.Generator,
    settings: CordonSettings,
    *,
    head_z: float,
    bend: float,
    side: float,
    wander: float,
) -> FloatArray:
    """The trunk from the ground to the head, ending in a quarter turn towards the arm."""
    z = np.arange(0.0, head_z - bend, 0.02)
    nx = SmoothNoise.draw(rng, shortest_m=0.15, longest_m=0.6)
    ny = SmoothNoise.draw(rng, shortest_m=0.15, longest_m=0.6)
    fade = 1.0 - z / (head_z - bend)
    trunk = np.stack(
        (wander * 0.8 * nx(z) * fade, wander * 0.8 * ny(z) * fade - side * 0.01 * fade, z), axis=1
    )
    angles = np.linspace(0.0, math.pi / 2.0, 8)[1:-1]
    turn = np.stack(
        (
            np.zeros_like(angles),
            side * bend * (1.0 - np.cos(angles)),
            head_z - bend + bend * np.sin(angles),
        ),
        axis=1,
    )
    del settings
    return np.asarray(np.concatenate((trunk, turn), axis=0), dtype=np.float64)


def _head_branch(*, head_z: float, bend: float, side: float) -> FloatArray:
    """The start of the second arm: from inside the trunk top, curving out along the wire."""
    angles = np.linspace(0.0, math.pi / 2.0, 7)[:-1]
    return np.stack(
        (
            np.zeros_like(angles),
            side * bend * (1.0 - np.cos(angles)),
            head_z - bend + bend * np.sin(angles),
        ),
        axis=1,
    )


def _cordon_radii(
    rng: np.random.Generator,
    settings: CordonSettings,
    s: FloatArray,
    *,
    radius: float,
    trunk_len: float,
    trunk: bool,
    length: float,
) -> FloatArray:
    along = np.clip((s - trunk_len) / max(length, 1e-6), 0.0, 1.0)
    base = radius * (1.0 - (1.0 - settings.tip_taper) * along)
    if trunk:
        trunk_radius = radius * settings.trunk_diameter_factor
        blend = np.clip((s - (trunk_len - 0.1)) / 0.15, 0.0, 1.0)
        base = np.where(s < trunk_len + 0.05, trunk_radius * (1 - blend) + base * blend, base)
    noise = SmoothNoise.draw(rng, shortest_m=0.05, longest_m=0.3)
    return np.asarray(base * (1.0 + settings.radius_variation * noise(s)), dtype=np.float64)


# --- spurs and canes ---------------------------------------------------------------------------


def _spur_positions(rng: np.random.Generator, settings: SpurSettings, length: float) -> list[float]:
    positions = []
    s = _uniform(rng, settings.first_offset_m)
    while s < length - 0.03:
        positions.append(s)
        s += _uniform(rng, settings.spacing_m)
    return positions


def _grow_spur(rng: np.random.Generator, settings: SpurSettings, cordon: Tube, s: float) -> Tube:
    """A short, slightly crooked stub on top of the cordon at arc length `s`."""
    r_cordon = cordon.radius_at(s)
    tangent = cordon.tangent_at(s)
    lean = float(rng.normal(0.0, 0.35))
    tilt = float(rng.normal(0.0, 0.2))
    along = np.array([0.0, 1.0 if tangent[1] >= 0 else -1.0, 0.0])
    direction = _unit(UP + math.tan(lean) * along + np.array([tilt, 0.0, 0.0]))
    base = cordon.point_at(s) + direction * 0.3 * r_cordon
    length = _uniform(rng, settings.length_m) + 0.7 * r_cordon
    radius = r_cordon * _uniform(rng, settings.diameter_factor)
    kink = _unit(direction + rng.normal(0.0, 0.25, size=3))
    mid = base + direction * length * 0.5
    tip = mid + kink * length * 0.5
    return Tube(np.stack((base, mid, tip)), np.array([radius, radius * 0.92, radius * 0.85]))


def _canes_on_spur(
    rng: np.random.Generator,
    settings: VineGrowthSettings,
    cordon: Cordon,
    spur_index: int,
    spur: Tube,
    ids: _Ids,
) -> list[Cane]:
    ss = settings.spurs
    if rng.random() < ss.missing_probability:
        return []
    weights = np.asarray(ss.canes_per_spur_weights, dtype=np.float64)
    count = int(rng.choice(len(weights), p=weights / weights.sum())) + 1
    spur_dir = spur.tangent_at(spur.length_m)
    canes = []
    for k in range(count):
        fan = (k - (count - 1) / 2.0) * 0.35
        start = spur.points[-1] - spur_dir * 0.5 * spur.radii[-1]
        habit = _draw_habit(rng, settings.canes)
        tube = _grow_cane_tube(
            rng, settings.canes, start=start, habit=habit, fan=fan, max_radius=spur.radii[-1]
        )
        canes.append(
            Cane(
                id=ids.take(),
                parent_kind=ParentKind.CORDON,
                parent_id=cordon.id,
                parent_s_m=cordon.spur_positions_m[spur_index],
                spur_index=spur_index,
                habit=habit,
                tube=tube,
            )
        )
    return canes


def _draw_habit(rng: np.random.Generator, settings: CaneSettings) -> Habit:
    u = rng.random()
    if u < settings.downward_probability:
        return Habit.DOWNWARD
    if u < settings.downward_probability + settings.sideways_probability:
        return Habit.SIDEWAYS
    return Habit.UPRIGHT


def _initial_direction(
    rng: np.random.Generator, settings: CaneSettings, habit: Habit, fan: float
) -> FloatArray:
    """The cane's starting direction: an angle from vertical in the row plane, a little out."""
    if habit is Habit.UPRIGHT:
        angle = float(rng.normal(0.0, settings.upright_spread_rad)) + fan
    else:
        angle = float(rng.choice([-1.0, 1.0])) * _uniform(rng, settings.sideways_angle_rad)
    out = float(rng.normal(0.0, settings.out_of_plane_rad))
    return _unit(np.array([math.sin(out), math.sin(angle), math.cos(angle) * math.cos(out)]))


def _grow_cane_tube(
    rng: np.random.Generator,
    settings: CaneSettings,
    *,
    start: FloatArray,
    habit: Habit,
    fan: float = 0.0,
    direction: FloatArray | None = None,
    base_radius: float | None = None,
    length: float | None = None,
    max_radius: float = math.inf,
) -> Tube:
    """March the centreline in steps of `step_m`, bending at random and towards its habit."""
    d = _initial_direction(rng, settings, habit, fan) if direction is None else _unit(direction)
    planned = _uniform(rng, settings.length_m) if length is None else length
    radius = _uniform(rng, settings.base_diameter_m) / 2.0 if base_radius is None else base_radius
    radius = min(radius, 0.8 * max_radius)
    tip_fraction = _uniform(rng, settings.tip_diameter_fraction)
    h = settings.step_m
    steps = math.ceil(planned / h)
    kicks = rng.normal(0.0, settings.bend_rad_per_sqrt_m * math.sqrt(h), size=(steps, 3))
    points = _march(settings, habit, np.asarray(start, dtype=np.float64), d, kicks, h)
    centreline = np.asarray(points)
    s_all = polyline_arc_lengths(centreline)
    taper = 1.0 - (1.0 - tip_fraction) * np.clip(s_all / planned, 0.0, 1.0) ** 0.8
    return Tube(centreline, radius * taper)


Vec = tuple[float, float, float]


def _normalised(x: float, y: float, z: float) -> Vec:
    n = math.sqrt(x * x + y * y + z * z)
    return (x / n, y / n, z / n)


def _march(
    settings: CaneSettings,
    habit: Habit,
    start: FloatArray,
    direction: FloatArray,
    kicks: FloatArray,
    h: float,
) -> list[Vec]:
    """March a cane centreline.

    Per step a random kick orthogonal to the direction, then the pull of the habit
    (`_tropism`); growth stops at the hedge or near the ground. Plain floats: this loop runs
    for every step of every cane.
    """
    d: Vec = (float(direction[0]), float(direction[1]), float(direction[2]))
    initial = d
    points: list[Vec] = [(float(start[0]), float(start[1]), float(start[2]))]
    for step, (kx, ky, kz) in enumerate(kicks.tolist()):
        along = kx * d[0] + ky * d[1] + kz * d[2]
        d = _normalised(
            d[0] + kx - along * d[0], d[1] + ky - along * d[1], d[2] + kz - along * d[2]
        )
        target, pull = _tropism(settings, habit, points[-1], initial, step * h)
        w = min(pull * h, 0.5)
        d = _normalised(
            d[0] + w * (target[0] - d[0]),
            d[1] + w * (target[1] - d[1]),
            d[2] + w * (target[2] - d[2]),
        )
        p = points[-1]
        nxt = (p[0] + h * d[0], p[1] + h * d[1], p[2] + h * d[2])
        if not _inside_hedge(settings, nxt):
            break
        points.append(nxt)
    if len(points) < 3:  # a stub cut by the hedge right away: keep a short piece
        p = points[0]
        points = [
            (p[0] + k * 0.5 * h * d[0], p[1] + k * 0.5 * h * d[1], p[2] + k * 0.5 * h * d[2])
            for k in range(3)
        ]
    return points


def _tropism(
    settings: CaneSettings, habit: Habit, p: Vec, initial: Vec, s: float
) -> tuple[Vec, float]:
    """Where the growth direction is pulled, and how hard [1/m]."""
    if habit is Habit.DOWNWARD:
        return (0.0, 0.0, -1.0), settings.droop_rate_per_m * min(1.0, s / 0.15)
    if habit is Habit.SIDEWAYS:
        return _normalised(initial[0], initial[1], initial[2] - 0.3 * s), 0.8
    # Upright and laterals: vertical, drawn back between the catch wires (x = 0).
    pull = settings.upright_pull_per_m * (0.6 if habit is Habit.LATERAL else 1.0)
    return _normalised(-2.0 * p[0], 0.0, 1.0), pull


def _inside_hedge(settings: CaneSettings, p: Vec) -> bool:
    return (
        p[2] <= settings.hedge_height_m
        and abs(p[0]) <= settings.hedge_half_width_m
        and p[2] >= settings.min_height_m
    )


def _maybe_lateral(
    rng: np.random.Generator,
    settings: CaneSettings,
    parent: Cane,
    node_s: list[float],
    ids: _Ids,
) -> Cane | None:
    """With `lateral_probability`, a lateral cane from one of the parent's upper nodes."""
    if rng.random() >= settings.lateral_probability:
        return None
    candidates = node_s[settings.lateral_first_node - 1 :]
    if not candidates:
        return None
    s = float(candidates[int(rng.integers(len(candidates)))])
    tangent = parent.tube.tangent_at(s)
    side = _unit(np.cross(tangent, [1.0, 0.0, 0.0]) + 1e-9)
    angle = _uniform(rng, settings.lateral_angle_rad) * float(rng.choice([-1.0, 1.0]))
    direction = math.cos(angle) * tangent + math.sin(angle) * side
    length = parent.tube.length_m * _uniform(rng, settings.lateral_length_factor)
    tube = _grow_cane_tube(
        rng,
        settings,
        start=parent.tube.point_at(s),
        habit=Habit.LATERAL,
        direction=direction,
        base_radius=0.6 * parent.tube.radius_at(s),
        length=max(length, 0.1),
    )
    return Cane(
        id=ids.take(),
        parent_kind=ParentKind.CANE,
        parent_id=parent.id,
        parent_s_m=round(s, 7),
        spur_index=None,
        habit=Habit.LATERAL,
        tube=tube,
    )


# --- nodes -------------------------------------------------------------------------------------


def _node_positions(rng: np.random.Generator, settings: NodeSettings, tube: Tube) -> list[float]:
    """Arc lengths of the nodes: a short first internode, then longer ones up the cane."""
    end = tube.length_m - settings.min_distance_to_tip_m
    s = _uniform(rng, settings.first_internode_m)
    positions = []
    index = 1
    while s <= end:
        positions.append(s)
        growth = 1.0 - math.exp(-index / settings.internode_growth_nodes)
        internode = settings.internode_base_m + growth * (
            settings.internode_max_m - settings.internode_base_m
        )
        jitter = settings.internode_jitter
        s += internode * float(rng.uniform(1.0 - jitter, 1.0 + jitter))
        index += 1
    return positions


def _make_nodes(
    rng: np.random.Generator,
    settings: NodeSettings,
    canes: list[Cane],
    plan: dict[int, list[float]],
    ids: _Ids,
) -> list[Node]:
    nodes = []
    for cane in canes:
        phase = float(rng.uniform(0.0, 2.0 * math.pi))
        for index, s in enumerate(plan[cane.id], start=1):
            tangent = cane.tube.tangent_at(s)
            e1 = _unit(np.cross(tangent, [1.0, 0.0, 0.0]) + np.array([0.0, 0.0, 1e-6]))
            e2 = np.cross(tangent, e1)
            angle = phase + math.pi * index + float(rng.normal(0.0, 0.3))  # alternate sides
            bud = _unit(math.cos(angle) * e1 + math.sin(angle) * e2)
            r_cane = cane.tube.radius_at(s)
            radius = settings.bulge_ratio * r_cane
            nodes.append(
                Node(
                    id=ids.take(),
                    cane_id=cane.id,
                    index=index,
                    s_m=s,
                    position=cane.tube.point_at(s),
                    tangent=tangent,
                    bud_direction=bud,
                    radius_m=radius,
                    length_m=settings.bulge_length_ratio * 2.0 * radius,
                    bud_height_m=settings.bud_height_ratio * r_cane,
                )
            )
    return nodes
