"""Clearance and contacts of the arm and shear against the vine and trellis over a replay.

At every sample the robot's links are boxed (PyBullet AABBs grown by the query distance); the
vine and trellis bodies overlapping a box are queried with `getClosestPoints` (exact distances on
the static concave meshes). A pair closer than `min_clearance_m` is a contact. A contact is
allowed only with the target cane of the cut in progress (or a node on it), within
`contact_zone_radius_m` of that cut, during the cut's own approach/cut/retreat segments; every
other contact fails the plan. Allowed contacts are left out of the clearance figure.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from prunebot.native_output import quiet_native_stderr
from prunebot.validation.replay import BodyInfo, ReplayWorld
from prunebot.validation.report import ContactRecord
from prunebot.validation.settings import ClearanceSettings

with quiet_native_stderr():  # PyBullet prints its build time on stderr when imported
    import pybullet as p


@dataclass(frozen=True)
class ActiveCut:
    """The cut whose contact exception applies at a sample: its cane and its point [m]."""

    cut_id: str
    cane_id: str
    p_base: np.ndarray


@dataclass
class ClearanceResult:
    """What the replay found.

    Attributes:
        min_clearance_m: smallest distance to any part of the vine or trellis outside the contact
            exception [m] (the query distance when nothing came closer).
        min_clearance_t: when it happened [s] (None when nothing came within the query distance).
        min_clearance_body: to what (label).
        min_clearance_link: from which robot link.
        clearance_per_sample_m: per-sample minimum, shape (N,).
        contacts: contact intervals in time order.

    """

    min_clearance_m: float
    min_clearance_t: float | None
    min_clearance_body: str | None
    min_clearance_link: str | None
    clearance_per_sample_m: np.ndarray
    contacts: list[ContactRecord] = field(default_factory=list)

    @property
    def forbidden_contacts(self) -> list[ContactRecord]:
        """Contacts outside the exception."""
        return [c for c in self.contacts if not c.allowed]


class ClearanceMonitor:
    """Accumulates clearance and contacts sample by sample over one replay."""

    def __init__(self, world: ReplayWorld, settings: ClearanceSettings, *, n_samples: int) -> None:
        self.world = world
        self.settings = settings
        self.targets = {
            body: info
            for body, info in world.bodies.items()
            if settings.include_ground or info.kind != "ground"
        }
        self.links = {
            world.arm: _link_names(world.arm, world.client),
            world.shear: _link_names(world.shear, world.client),
        }
        self.per_sample = np.full(n_samples, settings.query_distance_m)
        self.best: tuple[float, float | None, str | None, str | None] = (
            settings.query_distance_m,
            None,
            None,
            None,
        )
        self.contacts: list[ContactRecord] = []
        self._open: dict[tuple[str, str], ContactRecord] = {}

    def observe(self, sample: int, t: float, active: ActiveCut | None) -> None:
        """Query the current pose (the caller has posed the robot)."""
        seen: set[tuple[str, str]] = set()
        for robot_body, bodies in self._candidates().items():
            for body in bodies:
                points = p.getClosestPoints(
                    robot_body,
                    body,
                    self.settings.query_distance_m,
                    physicsClientId=self.world.client,
                )
                if points:
                    self._points(sample, t, robot_body, self.targets[body], points, active, seen)
        for key in [k for k in self._open if k not in seen]:
            self.contacts.append(self._open.pop(key))

    def result(self) -> ClearanceResult:
        """The figures so far (closes any contact still open)."""
        self.contacts.extend(self._open.values())
        self._open.clear()
        self.contacts.sort(key=lambda c: (c.t_start, c.robot_link, c.body))
        distance, t, body, link = self.best
        return ClearanceResult(
            min_clearance_m=distance,
            min_clearance_t=t,
            min_clearance_body=body,
            min_clearance_link=link,
            clearance_per_sample_m=self.per_sample,
            contacts=self.contacts,
        )

    def _candidates(self) -> dict[int, set[int]]:
        """Per robot body, the target bodies whose AABB overlaps a grown link AABB."""
        grow = self.settings.query_distance_m
        found: dict[int, set[int]] = {}
        for robot_body, links in self.links.items():
            hits: set[int] = set()
            for link in links:
                low, high = p.getAABB(robot_body, link, physicsClientId=self.world.client)
                overlapping = p.getOverlappingObjects(
                    [v - grow for v in low],
                    [v + grow for v in high],
                    physicsClientId=self.world.client,
                )
                hits.update(b for b, _ in overlapping or () if b in self.targets)
            found[robot_body] = hits
        return found

    def _points(
        self,
        sample: int,
        t: float,
        robot_body: int,
        info: BodyInfo,
        points: tuple[tuple[object, ...], ...],
        active: ActiveCut | None,
        seen: set[tuple[str, str]],
    ) -> None:
        """Fold one getClosestPoints answer (robot body vs one target body) into the figures."""
        distances = np.array([pt[8] for pt in points], dtype=float)
        links = np.array([pt[3] for pt in points], dtype=int)
        allowed = np.zeros(len(points), dtype=bool)
        if active is not None and info.cane_id == active.cane_id:
            on_body = np.array([pt[6] for pt in points], dtype=float)
            reach = np.linalg.norm(on_body - active.p_base, axis=1)
            allowed = reach <= self.settings.contact_zone_radius_m
        names = self.links[robot_body]
        if not allowed.all():
            forbidden = np.flatnonzero(~allowed)
            nearest = forbidden[int(np.argmin(distances[forbidden]))]
            distance = float(distances[nearest])
            self.per_sample[sample] = min(self.per_sample[sample], distance)
            if distance < self.best[0]:
                self.best = (distance, t, info.label, names.get(int(links[nearest]), "?"))
        close = distances < self.settings.min_clearance_m
        for link in np.unique(links[close]):
            rows = close & (links == link)
            self._contact(
                (names.get(int(link), "?"), info.label),
                t,
                float(distances[rows].min()),
                allowed=bool(allowed[rows].all()),
                cut_id=None if active is None else active.cut_id,
                seen=seen,
            )

    def _contact(
        self,
        key: tuple[str, str],
        t: float,
        distance: float,
        *,
        allowed: bool,
        cut_id: str | None,
        seen: set[tuple[str, str]],
    ) -> None:
        """Open or extend the contact interval of (robot link, body label)."""
        seen.add(key)
        interval = self._open.get(key)
        if interval is None:
            self._open[key] = ContactRecord(
                robot_link=key[0],
                body=key[1],
                t_start=t,
                t_end=t,
                min_distance_m=distance,
                allowed=allowed,
                cut_id=cut_id,
            )
            return
        self._open[key] = interval.model_copy(
            update={
                "t_end": t,
                "min_distance_m": min(interval.min_distance_m, distance),
                "allowed": interval.allowed and allowed,
            }
        )


def _link_names(body: int, client: int) -> dict[int, str]:
    """Link index -> link name, with -1 for the base."""
    names = {-1: p.getBodyInfo(body, physicsClientId=client)[0].decode()}
    for index in range(p.getNumJoints(body, physicsClientId=client)):
        names[index] = p.getJointInfo(body, index, physicsClientId=client)[12].decode()
    return names
