"""Arenas: the table-top scene of the Fetch tasks."""

from collections.abc import Sequence

from dm_control import composer

from tasks.common.assets import asset_path


class TableArena(composer.Arena):
    """Floor, table, light and cameras from `assets/fetch/scene.xml`, resized per workspace."""

    def _build(
        self,
        table_pos: Sequence[float] = (1.3, 0.75, 0.2),
        table_size: Sequence[float] = (0.25, 0.35, 0.2),
        table_friction: Sequence[float] = (1.0, 0.005, 0.0001),
        floor_pos: Sequence[float] = (0.8, 0.75, 0.0),
        floor_size: Sequence[float] = (0.85, 0.7, 1.0),
        name: str = "table_arena",
    ):
        super()._build(name=name, xml_path=str(asset_path("fetch", "scene.xml")))
        self._table = self._mjcf_root.find("geom", "table")
        self._table.pos = list(table_pos)
        self._table.size = list(table_size)
        self._table.friction = list(table_friction)
        floor = self._mjcf_root.find("geom", "floor")
        floor.pos = list(floor_pos)
        floor.size = list(floor_size)

    @property
    def table(self):
        return self._table

    @property
    def table_top(self) -> float:
        """Height of the table's top face (m)."""
        return float(self._table.pos[2] + self._table.size[2])
