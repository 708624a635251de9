"""Props: objects to manipulate and goal markers.

Any free `composer.Entity` works as the object of a task; these are the ones the reference
tasks use. Sizes, masses and frictions are constructor arguments.
"""

from collections.abc import Sequence

from dm_control import composer, mjcf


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
            contype=0,
            conaffinity=0,
            group=2,
            mass=1e-6,
        )

    @property
    def mjcf_model(self):
        return self._mjcf_root
