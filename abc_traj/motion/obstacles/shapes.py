"""Obstacle shapes in the motion plane: the :class:`Obstacle` interface and its four shapes.

Every shape is a convex set C = core ⊕ disc(ρ_c): a point (circle), a segment (capsule) or a
convex polygon (rectangle, polygon, ρ_c = 0) grown by its curvature radius ρ_c. That one fact
gives what the planner needs from a shape:

* a signed gap from the arm's link segments (negative inside), vectorised over any leading axes;
  links may be capsules, whose radius is subtracted;
* inflation by a safety margin: the gap minus the margin is the exact signed gap to C ⊕ disc(margin);
* ρ_c for the swept bound between samples (:func:`abc_traj.motion.obstacles.swept_gaps`);
* its JSON form, its matplotlib patch and its meshcat geometry (a prism along the plane normal).

A shape registers itself by subclassing :class:`Obstacle` with its own ``shape`` name, its
``json_fields`` and its ``cli_option``: :data:`SHAPES` then holds it, and the JSON reader
(:func:`abc_traj.motion.obstacles.obstacle_from_dict`), scene files and the command line take it with no
other change (docs/EXTENDING.md shows one).

Lengths are in m, angles in the JSON and on the command line in degrees. The distances are
computed in :mod:`abc_traj.motion.obstacles.geometry` (docs/METHOD.md §3); §4 has the swept bound.

Every shape is checked and made robust when it is made, so the native code that measures it (the
compiled kernels, coal) never sees degenerate geometry: numbers within ±:data:`LARGEST_M`;
polygon vertices within :data:`TOLERANCE_M` of the one before are merged, and a vertex within it
of the line through its neighbours is dropped (it changes the shape by less than that); a capsule
whose ends are that close is a disc; and what is still thinner than :data:`TOLERANCE_M` (a sliver
polygon, a rectangle, a radius) is refused with one sentence. coal gets a polygon's prism with its
faces given, never a hull to find (its hull of a thin prism crashes the process).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .geometry import cross, ends_to_links, links_cross, points_to_segments, polygon_gaps, segment_distances

__all__ = [
    "Obstacle",
    "ShapeField",
    "ShapeOption",
    "Circle",
    "Rectangle",
    "ConvexPolygon",
    "Capsule",
    "SHAPES",
    "TOLERANCE_M",
    "LARGEST_M",
]

# Lengths below this are rounding noise to the native code: vertices closer are one, a vertex this
# near the line through its neighbours lies on it, and nothing thinner is an obstacle. It is far
# above double rounding at LARGEST_M (1e-13 m) and far below any safety margin.
TOLERANCE_M = 1e-6
LARGEST_M = 1e3  # every coordinate and size within ±1 km, so that squares and sums stay exact enough


def _prism_mesh(outline: np.ndarray, height_m: float) -> tuple[np.ndarray, list[tuple[int, int, int]]]:
    """The convex counter-clockwise ``outline`` (V, 2) extruded ±height/2 along z: its corners
    (2V, 3), bottom then top, and its outward triangles."""
    count = len(outline)
    bottom = np.column_stack([outline, np.full(count, -0.5 * height_m)])
    top = np.column_stack([outline, np.full(count, 0.5 * height_m)])
    fan = [(0, i, i + 1) for i in range(1, count - 1)]
    faces = [(a + count, b + count, c + count) for a, b, c in fan] + [(a, c, b) for a, b, c in fan]
    for i in range(count):
        j = (i + 1) % count
        faces += [(i, j, j + count), (i, j + count, i + count)]
    return np.vstack([bottom, top]), faces


def _prism(outline: np.ndarray, height_m: float):
    """A meshcat triangle mesh of the prism of ``outline`` (:func:`_prism_mesh`)."""
    import meshcat.geometry as mg

    corners, faces = _prism_mesh(outline, height_m)
    return mg.TriangularMeshGeometry(corners, np.array(faces))


def _plane_pose(rotation_2d: Sequence[Sequence[float]], center: Sequence[float]) -> np.ndarray:
    """4×4 pose in plane coordinates of a shape turned by ``rotation_2d`` about the normal."""
    pose = np.eye(4)
    pose[:2, :2] = rotation_2d
    pose[:2, 3] = center
    return pose


def _finite(values: Sequence[float], size: int, what: str) -> np.ndarray:
    array = np.asarray(values, float).ravel()
    if array.size != size or not np.all(np.isfinite(array)):
        raise ValueError(f"{what} needs {size} finite numbers, got {list(np.ravel(values))}")
    return array


def _lengths(values: Sequence[float], what: str, least_m: float = -LARGEST_M) -> None:
    """Refuse lengths (m) outside [least_m, LARGEST_M] (coordinates: within ±LARGEST_M)."""
    array = np.asarray(values, float)
    if not np.all((array >= least_m) & (array <= LARGEST_M)):
        got = ", ".join(f"{v:g}" for v in array.ravel())
        raise ValueError(f"{what} must lie in [{least_m:g}, {LARGEST_M:g}] m, got {got}")


def _point(value, what: str) -> tuple[float, float]:
    x, y = _finite(value, 2, what)
    _lengths((x, y), what)
    return (float(x), float(y))


def _robust_outline(points: np.ndarray) -> np.ndarray:
    """A polygon's vertices (V, 2) in order, less each vertex within :data:`TOLERANCE_M` of the
    one before it or of the line through its two neighbours, until none is: either moves the
    boundary by less than the tolerance."""
    kept = [np.asarray(p, float) for p in points]
    dropped = True
    while dropped and len(kept) >= 3:
        dropped = False
        for i in range(len(kept) - 1, -1, -1):  # from the end, so that deletions keep indices
            if len(kept) < 3:
                break
            before, here, after = kept[i - 1], kept[i], kept[(i + 1) % len(kept)]
            chord = after - before
            chord_m = float(np.hypot(*chord))
            off_line_m = abs(float(cross(chord, here - before))) / chord_m if chord_m > TOLERANCE_M else 0.0
            if float(np.hypot(*(here - before))) <= TOLERANCE_M or off_line_m <= TOLERANCE_M:
                del kept[i]
                dropped = True
    return np.array(kept).reshape(-1, 2)


def _width_m(ccw: np.ndarray) -> float:
    """The width (m) of a convex counter-clockwise polygon: the least, over its edges, of the
    farthest vertex's height above the edge's line."""
    edges = np.roll(ccw, -1, axis=0) - ccw
    inward = np.stack([-edges[:, 1], edges[:, 0]], axis=1) / np.linalg.norm(edges, axis=1)[:, None]
    heights = np.einsum("ek,vek->ve", inward, ccw[:, None, :] - ccw[None, :, :])
    return float(heights.max(axis=0).min())


# ----------------------------------------------------------------------------- registry
@dataclass(frozen=True)
class ShapeField:
    """One key of a shape's JSON form, named as the shape's dataclass field; on the command line
    and in scene files its numbers come in the order of the shape's fields."""

    name: str
    numbers: int | None = 1  # 1: a length or an angle; 2: a point (x, y); None: a list of points
    default: float | None = None  # the value of a key left out of the JSON form; None: required
    at_least: int = 1  # the fewest points of a list


@dataclass(frozen=True)
class ShapeOption:
    """A shape's command-line option: ``flag`` takes the numbers of its fields (lengths in m,
    angles in degrees), one option per obstacle, repeatable."""

    flag: str  # "--obstacle"
    metavar: tuple[str, ...] | str  # one name per number, or one for a list of points
    help: str
    unit: str = "m"  # of every number, for the allowed range; "" where lengths and angles mix


# shape name → class, in registration order (as --help lists their options): a shape that refines
# another (a subclass) comes before it. A problem's obstacles keep the order they are given in.
SHAPES: dict[str, type[Obstacle]] = {}


def _register(cls: type[Obstacle]) -> None:
    taken = [known for known in SHAPES.values()
             if cls.shape == known.shape or cls.cli_option.flag == known.cli_option.flag]
    if taken:
        raise ValueError(f"the obstacle shape {cls.__name__} takes the name {cls.shape!r} or the option "
                         f"{cls.cli_option.flag} of {taken[0].__name__}")
    entries = list(SHAPES.items())
    at = next((i for i, (_, known) in enumerate(entries) if issubclass(cls, known)), len(entries))
    entries.insert(at, (cls.shape, cls))
    SHAPES.clear()
    SHAPES.update(entries)


# ----------------------------------------------------------------------------- interface
class Obstacle(ABC):
    """A convex obstacle in the motion plane (plane coordinates, m); see the module.

    A subclass that sets ``shape`` in its own body is registered in :data:`SHAPES`; it also sets
    ``json_fields`` (its dataclass fields that make up its JSON form) and ``cli_option``.
    """

    shape: ClassVar[str]  # the "shape" key of the JSON form
    json_fields: ClassVar[tuple[ShapeField, ...]]
    cli_option: ClassVar[ShapeOption]

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        if "shape" in cls.__dict__:
            _register(cls)

    @abstractmethod
    def link_gaps(self, chain_points: np.ndarray, link_radii_m: float | np.ndarray = 0.0) -> np.ndarray:
        """Signed gap (m) from each link to the obstacle, negative inside.

        ``chain_points`` (..., L + 1, 2): segment l runs from point l to point l + 1;
        ``link_radii_m`` (scalar or (L,)) makes the links capsules. Returns (..., L).
        """

    def inflated_gaps(self, chain_points: np.ndarray, margin_m: float, link_radii_m: float | np.ndarray = 0.0):
        """Signed gap (m) to the obstacle inflated by ``margin_m``: exact, since it is convex."""
        return self.link_gaps(chain_points, link_radii_m) - margin_m

    @abstractmethod
    def contains(self, points: np.ndarray) -> np.ndarray:
        """(..., 2) points → (...,) True inside or on the boundary (an independent check)."""

    @property
    @abstractmethod
    def curvature_radius_m(self) -> float:
        """The radius ρ_c by which the shape's core (point, segment or polygon) is grown."""

    @property
    def size_m(self) -> float:
        """A length that makes depths into the obstacle relative: its radius (the curvature
        radius), or for a polygon 2·area / perimeter (the inscribed radius of a regular one)."""
        return self.curvature_radius_m

    @abstractmethod
    def outline(self, margin_m: float = 0.0, arc_points: int = 32) -> np.ndarray:
        """(V, 2) counter-clockwise boundary of the obstacle inflated by ``margin_m``, arcs
        approximated by ``arc_points`` per full turn (for drawings and meshes)."""

    def as_dict(self) -> dict:
        """The JSON form: the "shape" key and the ``json_fields``; :func:`obstacle_from_dict` reads
        it back."""
        form: dict = {"shape": self.shape}
        for spec in self.json_fields:
            value = getattr(self, spec.name)
            if spec.numbers == 1:
                form[spec.name] = float(value)
            elif spec.numbers is None:
                form[spec.name] = [[float(x), float(y)] for x, y in value]
            else:
                form[spec.name] = [float(v) for v in value]
        return form

    @classmethod
    def from_dict(cls, data: dict) -> Obstacle:
        """The shape from its JSON form (ValueError or KeyError on a bad one)."""
        values = {}
        for spec in cls.json_fields:
            value = data[spec.name] if spec.default is None else data.get(spec.name, spec.default)
            what = f"a {cls.shape}'s {spec.name}"
            if spec.numbers == 1:
                values[spec.name] = float(value)
            elif spec.numbers is None:
                values[spec.name] = tuple(_point(v, what) for v in value)
            else:
                values[spec.name] = tuple(float(v) for v in _finite(value, spec.numbers, what))
        return cls(**values)

    @abstractmethod
    def describe(self) -> str:
        """Where and how big, in words, for reports: "circle at (0.3, -0.3) m, r 0.05 m"."""

    def patch(self, margin_m: float = 0.0, **style):
        """A matplotlib patch of the obstacle inflated by ``margin_m``."""
        from matplotlib.patches import Polygon

        return Polygon(self.outline(margin_m, arc_points=96), closed=True, **style)

    def meshcat_geometry(self, height_m: float):
        """meshcat geometry of the obstacle as a prism ``height_m`` thick along the plane normal,
        and its 4×4 pose in plane coordinates (x, y in the plane, z along the normal)."""
        return _prism(self.outline(arc_points=48), height_m), np.eye(4)

    def compiled_core(self) -> np.ndarray | None:
        """The convex core (V, 2) in m that the compiled evaluation (:mod:`abc_traj.motion.fused`) grows by
        :attr:`curvature_radius_m`: one point, a segment's two ends or a counter-clockwise polygon;
        None for a shape it cannot evaluate (then the numpy evaluation is used)."""
        return None

    def _gaps_of(self, cls: type) -> bool:
        """Whether this shape's gaps are those of the shipped ``cls`` (a subclass that computes its
        own has no compiled form unless it gives one)."""
        kind = type(self)
        return kind.link_gaps is cls.link_gaps and kind.inflated_gaps is cls.inflated_gaps

    def coal_geometry(self, height_m: float):
        """The obstacle as an exact coal shape, a prism ``height_m`` deep along the plane normal
        (a capsule lying in the plane), and its 4×4 pose in plane coordinates; None for a shape
        with no coal form (then only the planner's own check stands)."""
        return None

    def extent(self) -> np.ndarray:
        """(2, 2) lower and upper corners of the bounding box, m."""
        points = self.outline()
        return np.array([points.min(axis=0), points.max(axis=0)])


# -------------------------------------------------------------------------------- shapes
@dataclass(frozen=True)
class Circle(Obstacle):
    """A circular obstacle: centre (x, y) in plane coordinates (m) and radius (m, > 0)."""

    center: tuple[float, float]
    radius: float
    shape: ClassVar[str] = "circle"
    json_fields: ClassVar = (ShapeField("center", 2), ShapeField("radius"))
    cli_option: ClassVar = ShapeOption("--obstacle", ("CX", "CY", "R"),
                                       "circular obstacle: centre (m) and radius (m, > 0)")

    def __post_init__(self) -> None:
        values = np.array([*self.center, self.radius], float)
        if values.shape != (3,) or not np.all(np.isfinite(values)):
            raise ValueError(f"an obstacle needs a finite centre (x, y) and radius, got {self}")
        if self.radius <= 0:
            raise ValueError(f"an obstacle radius must be positive, got {self.radius:g} m")
        _lengths([self.radius], "a circle's radius", TOLERANCE_M)
        object.__setattr__(self, "center", _point(self.center, "a circle's centre"))  # hashable, floats
        object.__setattr__(self, "radius", float(self.radius))

    def link_gaps(self, chain_points, link_radii_m=0.0):
        return self.inflated_gaps(chain_points, 0.0, link_radii_m)

    def inflated_gaps(self, chain_points, margin_m, link_radii_m=0.0):
        # radius + margin first, as the circle's gap has always been computed (same rounding)
        centre = np.asarray(self.center, float)[None]
        return segment_distances(chain_points, centre)[..., 0] - (self.radius + margin_m) - link_radii_m

    def contains(self, points):
        return np.linalg.norm(np.asarray(points) - np.asarray(self.center), axis=-1) <= self.radius

    def compiled_core(self):
        return np.array([self.center], float) if self._gaps_of(Circle) else None

    @property
    def curvature_radius_m(self) -> float:
        return float(self.radius)

    def outline(self, margin_m=0.0, arc_points=32):
        angles = np.linspace(0.0, 2 * np.pi, arc_points, endpoint=False)
        return np.add(self.center, (self.radius + margin_m) * np.column_stack([np.cos(angles), np.sin(angles)]))

    def describe(self) -> str:
        return f"circle at ({self.center[0]:g}, {self.center[1]:g}) m, r {self.radius:g} m"

    def patch(self, margin_m=0.0, **style):
        from matplotlib.patches import Circle as CirclePatch

        return CirclePatch(self.center, self.radius + margin_m, **style)

    def meshcat_geometry(self, height_m):
        import meshcat.geometry as mg

        pose = np.eye(4)
        pose[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # meshcat's cylinder axis, local y, along z
        pose[:2, 3] = self.center
        return mg.Cylinder(height_m, float(self.radius)), pose

    def coal_geometry(self, height_m):
        import coal

        return coal.Cylinder(self.radius, height_m), _plane_pose(np.eye(2), self.center)


@dataclass(frozen=True)
class ConvexPolygon(Obstacle):
    """A convex polygon: its vertices (x, y) in m, in either order round the boundary, strictly
    convex (no three consecutive vertices in line), at least three."""

    vertices: tuple[tuple[float, float], ...]
    shape: ClassVar[str] = "polygon"
    json_fields: ClassVar = (ShapeField("vertices", None, at_least=3),)
    cli_option: ClassVar = ShapeOption("--polygon", "X Y", "convex polygon obstacle: its vertices x1 y1 x2 y2 "
                                                          "x3 y3 ... (m, at least three, in order round it)")
    _ccw: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        points = np.asarray(self.vertices, float)
        if points.ndim != 2 or points.shape[1] != 2 or len(points) < 3 or not np.all(np.isfinite(points)):
            raise ValueError(f"a polygon needs at least three finite vertices (x, y), got {self.vertices}")
        _lengths(points, "a polygon's vertices")
        points = _robust_outline(points)
        if len(points) < 3:
            raise ValueError(f"a polygon must enclose an area at least {TOLERANCE_M:g} m thick, but its vertices lie "
                             f"within {TOLERANCE_M:g} m of a line (give a thin obstacle as a capsule)")
        object.__setattr__(self, "vertices", tuple((float(x), float(y)) for x, y in points))
        edges = np.roll(points, -1, axis=0) - points
        turns = cross(edges, np.roll(edges, -1, axis=0))
        if not (np.all(turns > 0) or np.all(turns < 0)):
            raise ValueError("a polygon's vertices must go round a convex shape in order")
        angles = np.arctan2(turns, np.sum(edges * np.roll(edges, -1, axis=0), axis=1))
        if abs(abs(angles.sum()) - 2 * np.pi) > 1e-6:  # a star turns 4π or more
            raise ValueError("a polygon's vertices must go round a convex shape once, not cross over")
        ccw = points if turns[0] > 0 else points[::-1].copy()
        if _width_m(ccw) < TOLERANCE_M:
            raise ValueError(f"a polygon must be at least {TOLERANCE_M:g} m thick, got {_width_m(ccw):.3g} m "
                             "(give a thin obstacle as a capsule)")
        object.__setattr__(self, "_ccw", ccw)

    def link_gaps(self, chain_points, link_radii_m=0.0):
        return polygon_gaps(np.asarray(chain_points, float), self._ccw) - link_radii_m

    def compiled_core(self):
        return self._ccw.copy() if self._gaps_of(ConvexPolygon) else None

    def contains(self, points):
        points = np.asarray(points, float)
        edges = np.roll(self._ccw, -1, axis=0) - self._ccw
        return np.all(cross(edges, points[..., None, :] - self._ccw) >= 0, axis=-1)

    @property
    def curvature_radius_m(self) -> float:
        return 0.0

    @property
    def size_m(self) -> float:
        points, ends = self._ccw, np.roll(self._ccw, -1, axis=0)
        area = 0.5 * float(np.sum(cross(points, ends)))
        return 2 * area / float(np.sum(np.linalg.norm(ends - points, axis=1)))

    def outline(self, margin_m=0.0, arc_points=32):
        if margin_m <= 0:
            return self._ccw.copy()
        # each corner becomes an arc of radius margin between its two edges' normals
        points = []
        edges = np.roll(self._ccw, -1, axis=0) - self._ccw
        heading = np.arctan2(edges[:, 1], edges[:, 0]) - np.pi / 2  # outward normal of each edge
        for k, corner in enumerate(self._ccw):
            before, after = heading[k - 1], heading[k]
            turn = (after - before) % (2 * np.pi)
            steps = max(2, int(np.ceil(arc_points * turn / (2 * np.pi))) + 1)
            angles = before + np.linspace(0.0, turn, steps)
            points.append(corner + margin_m * np.column_stack([np.cos(angles), np.sin(angles)]))
        return np.vstack(points)

    def coal_geometry(self, height_m):
        import coal

        # The prism's faces are known: coal's own hull (qhull) of a thin prism crashes the process.
        points, faces = _prism_mesh(self._ccw, height_m)
        corners, triangles = coal.StdVec_Vec3s(), coal.StdVec_Triangle()
        for corner in points:
            corners.append(corner)
        for face in faces:
            triangles.append(coal.Triangle(*face))
        return coal.Convex(corners, triangles), np.eye(4)

    def describe(self) -> str:
        corners = ", ".join(f"({x:g}, {y:g})" for x, y in self.vertices)
        return f"polygon {corners} m"


@dataclass(frozen=True)
class Rectangle(ConvexPolygon):
    """A rectangle: centre (x, y) in m, width along its own x and height (m, > 0), turned by
    ``angle_deg`` counter-clockwise from the plane's x axis."""

    center: tuple[float, float] = (0.0, 0.0)
    width: float = 1.0
    height: float = 1.0
    angle_deg: float = 0.0
    vertices: tuple[tuple[float, float], ...] = field(init=False, default=())
    shape: ClassVar[str] = "rectangle"
    json_fields: ClassVar = (ShapeField("center", 2), ShapeField("width"), ShapeField("height"),
                             ShapeField("angle_deg", default=0.0))
    cli_option: ClassVar = ShapeOption("--rectangle", ("CX", "CY", "W", "H", "ANGLE"),
                                       "rectangular obstacle: centre (m), width and height (m, > 0), turned ANGLE "
                                       "degrees counter-clockwise from x", unit="")

    def __post_init__(self) -> None:
        _finite([*self.center, self.width, self.height, self.angle_deg], 5, "a rectangle")
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"a rectangle's width and height must be positive, got {self.width:g} m "
                             f"and {self.height:g} m")
        _lengths([self.width, self.height], "a rectangle's width and height", TOLERANCE_M)
        for name in ("width", "height", "angle_deg"):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "center", _point(self.center, "a rectangle's centre"))
        object.__setattr__(self, "vertices", tuple(map(tuple, self._corners())))
        super().__post_init__()

    def _corners(self) -> np.ndarray:
        turn = math.radians(self.angle_deg)
        axes = np.array([[math.cos(turn), math.sin(turn)], [-math.sin(turn), math.cos(turn)]])
        signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)
        half = 0.5 * np.array([self.width, self.height])
        return np.add(self.center, (signs * half) @ axes)

    def coal_geometry(self, height_m):
        import coal

        return coal.Box(self.width, self.height, height_m), self._pose()

    def _pose(self) -> np.ndarray:
        turn = math.radians(self.angle_deg)
        return _plane_pose([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]], self.center)

    def describe(self) -> str:
        return (f"rectangle at ({self.center[0]:g}, {self.center[1]:g}) m, {self.width:g} × {self.height:g} m, "
                f"turned {self.angle_deg:g}°")

    def meshcat_geometry(self, height_m):
        import meshcat.geometry as mg

        return mg.Box([float(self.width), float(self.height), float(height_m)]), self._pose()


@dataclass(frozen=True)
class Capsule(Obstacle):
    """A capsule (a stadium in the plane): the points within ``radius`` (m, > 0) of the segment
    from ``start`` to ``end`` (x, y in m; equal ends make a circle)."""

    start: tuple[float, float]
    end: tuple[float, float]
    radius: float
    shape: ClassVar[str] = "capsule"
    json_fields: ClassVar = (ShapeField("start", 2), ShapeField("end", 2), ShapeField("radius"))
    cli_option: ClassVar = ShapeOption("--capsule", ("X1", "Y1", "X2", "Y2", "R"),
                                       "capsule obstacle: the points within R (m, > 0) of the segment "
                                       "(X1, Y1)-(X2, Y2) (m)")

    def __post_init__(self) -> None:
        _finite([*self.start, *self.end, self.radius], 5, "a capsule")
        if self.radius <= 0:
            raise ValueError(f"a capsule's radius must be positive, got {self.radius:g} m")
        _lengths([self.radius], "a capsule's radius", TOLERANCE_M)
        start, end = _point(self.start, "a capsule's start"), _point(self.end, "a capsule's end")
        if math.dist(start, end) <= TOLERANCE_M:  # ends this close make a disc
            end = start
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "end", end)
        object.__setattr__(self, "radius", float(self.radius))

    def link_gaps(self, chain_points, link_radii_m=0.0):
        chain_points = np.asarray(chain_points, float)
        start, end = np.asarray(self.start, float), np.asarray(self.end, float)
        if np.array_equal(start, end):
            core = segment_distances(chain_points, start[None])[..., 0]
        else:
            core = np.minimum(
                segment_distances(chain_points, np.array([start, end])).min(axis=-1),
                ends_to_links(points_to_segments(chain_points, start[None], end[None]))[..., 0],
            )
            core = np.where(links_cross(chain_points, start, end), 0.0, core)
        return core - self.radius - link_radii_m

    def compiled_core(self):
        if not self._gaps_of(Capsule):
            return None
        return np.array([self.start] if self.start == self.end else [self.start, self.end], float)

    def contains(self, points):
        points = np.asarray(points, float)
        start, end = np.asarray(self.start, float), np.asarray(self.end, float)
        along = end - start
        length_sq = float(along @ along)
        fraction = np.clip(((points - start) @ along) / length_sq, 0, 1) if length_sq > 0 else 0.0
        nearest = start + np.multiply.outer(fraction, along)
        return np.linalg.norm(points - nearest, axis=-1) <= self.radius

    @property
    def curvature_radius_m(self) -> float:
        return float(self.radius)

    def outline(self, margin_m=0.0, arc_points=32):
        start, end = np.asarray(self.start, float), np.asarray(self.end, float)
        direction = end - start
        heading = math.atan2(direction[1], direction[0]) if np.any(direction) else 0.0
        steps = max(3, arc_points // 2 + 1)
        radius = self.radius + margin_m
        halves = []
        for centre, first in ((end, heading - np.pi / 2), (start, heading + np.pi / 2)):
            angles = first + np.linspace(0.0, np.pi, steps)
            halves.append(centre + radius * np.column_stack([np.cos(angles), np.sin(angles)]))
        return np.vstack(halves)

    def coal_geometry(self, height_m):
        import coal

        start, end = np.asarray(self.start, float), np.asarray(self.end, float)
        length = float(np.linalg.norm(end - start))
        if length == 0:  # a capsule with equal ends is a disc
            return Circle(self.start, self.radius).coal_geometry(height_m)
        along = np.append(end - start, 0.0) / length  # coal's capsule axis is its local z
        pose = np.eye(4)
        pose[:3, :3] = np.column_stack([[0.0, 0.0, 1.0], np.cross(along, [0.0, 0.0, 1.0]), along])
        pose[:2, 3] = 0.5 * (start + end)
        return coal.Capsule(self.radius, length), pose

    def describe(self) -> str:
        return (f"capsule ({self.start[0]:g}, {self.start[1]:g}) to ({self.end[0]:g}, {self.end[1]:g}) m, "
                f"r {self.radius:g} m")

