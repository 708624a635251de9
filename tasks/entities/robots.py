"""Robot entities built from the project's own MJCF."""

from dm_control import composer, mjcf

from tasks.common.assets import asset_path

ARM_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "upperarm_roll_joint",
    "elbow_flex_joint",
    "forearm_roll_joint",
    "wrist_flex_joint",
    "wrist_roll_joint",
)
FINGER_JOINTS = ("r_gripper_finger_joint", "l_gripper_finger_joint")


class Fetch(composer.Entity):
    """The Fetch arm on a fixed base, with a two-finger parallel gripper."""

    def _build(self, name: str = "fetch"):
        self._mjcf_root = mjcf.from_path(str(asset_path("fetch", "robot.xml")))
        self._mjcf_root.model = name
        self._gripper = self._mjcf_root.find("body", "gripper_link")
        self._grip_site = self._mjcf_root.find("site", "grip")
        self._arm_joints = tuple(self._mjcf_root.find("joint", j) for j in ARM_JOINTS)
        self._finger_joints = tuple(self._mjcf_root.find("joint", j) for j in FINGER_JOINTS)
        self._finger_actuators = tuple(
            self._mjcf_root.find("actuator", a) for a in ("r_gripper_finger", "l_gripper_finger")
        )
        self._grip_linvel = self._mjcf_root.find("sensor", "grip_linvel")

    @property
    def mjcf_model(self):
        return self._mjcf_root

    @property
    def gripper_body(self):
        return self._gripper

    @property
    def grip_site(self):
        return self._grip_site

    @property
    def arm_joints(self):
        return self._arm_joints

    @property
    def finger_joints(self):
        return self._finger_joints

    @property
    def finger_actuators(self):
        return self._finger_actuators

    @property
    def grip_linvel_sensor(self):
        return self._grip_linvel


HAND_JOINTS = (
    "WRJ1", "WRJ0",
    "FFJ3", "FFJ2", "FFJ1", "FFJ0",
    "MFJ3", "MFJ2", "MFJ1", "MFJ0",
    "RFJ3", "RFJ2", "RFJ1", "RFJ0",
    "LFJ4", "LFJ3", "LFJ2", "LFJ1", "LFJ0",
    "THJ4", "THJ3", "THJ2", "THJ1", "THJ0",
)  # fmt: skip
FINGERTIPS = ("fftip", "mftip", "rftip", "lftip", "thtip")
TOUCH_MARGIN = 0.002  # how far a touch site reaches past its collision geom (m)


class ShadowHand(composer.Entity):
    """The 24-joint Shadow Dexterous Hand with 20 position actuators (robot-facts B3-B6)."""

    def _build(self, name: str = "shadow_hand", touch_sensors: bool = False):
        """Args:
        touch_sensors: add a touch sensor over each of the 18 collision geoms of the palm and
            finger segments (a site of the geom's shape, TOUCH_MARGIN larger)."""
        self._mjcf_root = mjcf.from_path(str(asset_path("hand", "hand.xml")))
        self._mjcf_root.model = name
        self._joints = tuple(self._mjcf_root.find("joint", j) for j in HAND_JOINTS)
        self._actuators = tuple(self._mjcf_root.find_all("actuator"))
        self._fingertips = tuple(self._mjcf_root.find("site", s) for s in FINGERTIPS)
        self._palm = self._mjcf_root.find("body", "palm")
        self._touch_sensors = self._add_touch_sensors() if touch_sensors else ()

    def _add_touch_sensors(self):
        sensors = []
        for geom in self._mjcf_root.find_all("geom"):
            if not geom.name.startswith("C_") or geom.name == "C_wrist":
                continue
            size = [s + TOUCH_MARGIN for s in geom.size]
            placement = {"fromto": geom.fromto} if geom.fromto is not None else {"pos": geom.pos}
            site = geom.parent.add(
                "site",
                name="T_" + geom.name[2:],
                type=geom.type,
                size=size,
                group=4,
                rgba=[0.2, 0.8, 0.2, 0.3],
                **placement,
            )
            sensors.append(self._mjcf_root.sensor.add("touch", name=site.name, site=site))
        return tuple(sensors)

    @property
    def mjcf_model(self):
        return self._mjcf_root

    @property
    def joints(self):
        return self._joints

    @property
    def actuators(self):
        return self._actuators

    @property
    def fingertips(self):
        return self._fingertips

    @property
    def palm(self):
        return self._palm

    @property
    def touch_sensors(self):
        """The touch sensors (empty unless built with touch_sensors=True)."""
        return self._touch_sensors
