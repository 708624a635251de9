"""Props: objects to manipulate and goal markers.

Any free `composer.Entity` works as the object of a task; these are the ones the reference
tasks use. Sizes, masses and frictions are constructor arguments.
"""

from collections.abc import Sequence

from dm_control import composer, mjcf

# Geoms that show but never collide (group 2: drawn by default, ignored by contacts).
VISUAL_ONLY = {"contype": 0, "conaffinity": 0, "group": 2}


class PrimitiveProp(composer.Entity):
    """A single-geom rigid object (box, cylinder, sphere, capsule, ellipsoid)."""

    def _build(
        self,
        geom_type: str,
        size: Sequence[float],
        mass: float,
        friction: Sequence[float] = (1.0, 0.005, 0.0001),
        rgba: Sequence[float] = (0.85, 0.2, 0.15, 1.0),
        condim: int = 3,
        name: str = "object",
    ):
        if mass <= 0:
            raise ValueError(f"prop mass must be positive, got {mass}")
        if any(s <= 0 for s in size):
            raise ValueError(f"prop sizes must be positive, got {tuple(size)}")
        self._mjcf_root = mjcf.RootElement(model=name)
        self._geom = self._mjcf_root.worldbody.add(
            "geom",
            name="geom",
            type=geom_type,
            size=list(size),
            mass=mass,
            friction=list(friction),
            rgba=list(rgba),
            condim=condim,
        )

    @property
    def mjcf_model(self):
        return self._mjcf_root

    @property
    def geom(self):
        return self._geom


class Block(PrimitiveProp):
    """A cube; defaults are the reference block: 5 cm wide, 2 kg (robot-facts A7)."""

    def _build(
        self,
        half_size: float = 0.025,
        mass: float = 2.0,
        friction: Sequence[float] = (1.0, 0.005, 0.0001),
        rgba: Sequence[float] = (0.95, 0.6, 0.1, 1.0),
        name: str = "block",
    ):
        super()._build("box", [half_size] * 3, mass, friction, rgba, 3, name)


class Puck(PrimitiveProp):
    """A flat cylinder; defaults are the reference puck: r 2.5 cm, 4 cm tall, 2 kg, slippery."""

    def _build(
        self,
        radius: float = 0.025,
        half_height: float = 0.02,
        mass: float = 2.0,
        friction: Sequence[float] = (0.1, 0.005, 0.0001),
        rgba: Sequence[float] = (0.2, 0.3, 0.85, 1.0),
        name: str = "puck",
    ):
        super()._build("cylinder", [radius, half_height], mass, friction, rgba, 3, name)


class TargetMarker(composer.Entity):
    """A translucent sphere that shows the goal and never collides.

    The task attaches it on a mocap frame, so the goal is part of the simulation state.
    """

    def _build(self, radius: float = 0.02, rgba=(1.0, 0.1, 0.1, 0.6), name: str = "target"):
        self._mjcf_root = mjcf.RootElement(model=name)
        self._mjcf_root.worldbody.add(
            "geom",
            name="marker",
            type="sphere",
            size=[radius],
            rgba=list(rgba),
            mass=1e-6,
            **VISUAL_ONLY,
        )

    @property
    def mjcf_model(self):
        return self._mjcf_root


class FacedBlock(composer.Entity):
    """A cube with a differently coloured sticker on each face, so its orientation shows.

    Defaults are the reference hand block: 5 cm, density 567 (0.0709 kg), condim 4 (B7).
    """

    FACE_COLOURS = (
        (0.9, 0.15, 0.15, 1),
        (0.15, 0.7, 0.2, 1),
        (0.15, 0.3, 0.9, 1),
        (0.95, 0.85, 0.1, 1),
        (0.9, 0.45, 0.1, 1),
        (0.6, 0.2, 0.8, 1),
    )

    def _build(
        self,
        half_size: float = 0.025,
        density: float = 567.0,
        name: str = "block",
        visual_only: bool = False,
    ):
        self._mjcf_root = mjcf.RootElement(model=name)
        collide = VISUAL_ONLY if visual_only else {}
        alpha = 0.5 if visual_only else 1.0
        body = self._mjcf_root.worldbody
        body.add(
            "geom",
            name="geom",
            type="box",
            size=[half_size] * 3,
            density=density,
            condim=4,
            rgba=[0.92, 0.92, 0.92, alpha],
            **collide,
        )
        thickness, inset = 0.001, 0.7 * half_size
        for index, colour in enumerate(self.FACE_COLOURS):
            axis, sign = index // 2, 1 if index % 2 == 0 else -1
            pos, size = [0.0, 0.0, 0.0], [inset, inset, inset]
            pos[axis], size[axis] = sign * (half_size + thickness * 0.5), thickness * 0.5
            body.add(
                "geom",
                type="box",
                pos=pos,
                size=size,
                rgba=list(colour[:3]) + [alpha],
                mass=1e-6,
                **VISUAL_ONLY,
            )

    @property
    def mjcf_model(self):
        return self._mjcf_root


def hand_object(kind: str, visual_only: bool = False) -> composer.Entity:
    """The reference hand objects (robot-facts B7): "block", "egg" or "pen".

    With `visual_only`, a translucent non-colliding copy (the goal marker).

    Raises:
        ValueError: an unknown kind.
    """
    collide = VISUAL_ONLY if visual_only else {}
    alpha = 0.45 if visual_only else 1.0
    if kind == "block":
        return FacedBlock(visual_only=visual_only)
    if kind == "egg":
        prop = PrimitiveProp(
            "ellipsoid",
            [0.03, 0.03, 0.04],
            0.1508,
            condim=4,
            name="egg",
            rgba=(0.95, 0.9, 0.75, alpha),
        )
    elif kind == "pen":
        prop = PrimitiveProp(
            "capsule", [0.008, 0.1], 0.04236, condim=4, name="pen", rgba=(0.2, 0.3, 0.8, alpha)
        )
    else:
        raise ValueError(f"unknown hand object {kind!r}; expected block, egg or pen")
    for key, value in collide.items():
        setattr(prop.geom, key, value)
    return prop


def _is_zero(value) -> bool:
    return value is not None and float(value) == 0.0


def check_prop(prop: composer.Entity, task: str) -> None:
    """Checks that `prop` can be a task's free object, before the model is compiled.

    The task gives the object its free joint, so the prop must bring no joint of its own; it
    needs mass (a free body without it fails to compile with MuJoCo's "mass and inertia"
    error) and a geom that collides (without one it falls through the table).

    Raises:
        ValueError: naming the prop, the task and what is wrong.
    """
    if not isinstance(prop, composer.Entity):
        raise ValueError(f"prop must be a composer.Entity, got {type(prop).__name__}")
    root = prop.mjcf_model
    name = f"prop {root.model!r} of {task}"
    joints = root.find_all("joint")  # freejoints included (the same namespace)
    if joints:
        names = [joint.name or joint.tag for joint in joints]
        raise ValueError(
            f"{name} has its own joint(s) {names}; the task gives its object a free joint, so "
            "build the prop without joints"
        )
    geoms = root.find_all("geom")
    massive = any(not (_is_zero(g.mass) or (g.mass is None and _is_zero(g.density))) for g in geoms)
    inertial = any(
        body.inertial is not None and not _is_zero(body.inertial.mass)
        for body in root.find_all("body")
    )
    if not (massive or inertial):
        raise ValueError(f"{name} has no mass: give a geom a mass or density, or a body inertial")
    colliding = [g for g in geoms if not (_is_zero(g.contype) and _is_zero(g.conaffinity))]
    if not colliding:
        raise ValueError(
            f"{name} has no geom that collides (all have contype = conaffinity = 0, or there "
            "are no geoms): it would fall through the table"
        )
