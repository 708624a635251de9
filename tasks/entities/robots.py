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


class ShadowHand(composer.Entity):
    """The 24-joint Shadow Dexterous Hand with 20 position actuators (robot-facts B3-B6)."""

    def _build(self, name: str = "shadow_hand"):
        self._mjcf_root = mjcf.from_path(str(asset_path("hand", "hand.xml")))
        self._mjcf_root.model = name
        self._joints = tuple(self._mjcf_root.find("joint", j) for j in HAND_JOINTS)
        self._actuators = tuple(self._mjcf_root.find_all("actuator"))
        self._fingertips = tuple(self._mjcf_root.find("site", s) for s in FINGERTIPS)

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
