"""
The UR5e with a tool on its flange, in a BulletClient that the caller owns.

The tool hangs below the flange on a rigid holder (``holder_m`` along the flange's z), its
plate normal to the flange axis; with the flange pointing down the plate is horizontal and
the contact forces of a push lie in its plane, as the plane-stress FEA needs. The robot is
driven by Cartesian targets for the tool frame (inverse kinematics, then joint position
control with UR's torque limits).
"""

import pathlib
import tempfile
from typing import Optional, Sequence, Tuple

from lifespan_sim.contacts import ContactRecorder
from lifespan_sim.tool_body import tool_links
from lifespan_sim.ur5e import EFFORT_NM, JOINTS, nearest_ik, urdf as ur5e_urdf
from lifespan_tools.tool import Tool
from lifespan_tools.wrist import MassProperties
import numpy as np

#: The joint motors' torque limits and gains (UR's torques), the same at every substep.
_EFFORT, _KP, _KD = list(EFFORT_NM), [0.3] * 6, [1.0] * 6
# Flange pointing down (z = -world z), tool +y along world +x: columns are the tool axes.
DOWN_FORWARD = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def rotation_to_quaternion(r: np.ndarray) -> Tuple[float, float, float, float]:
    """Return the (x, y, z, w) quaternion of a rotation matrix."""
    m = np.asarray(r, dtype=float)
    w = np.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2.0
    x = np.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2.0
    y = np.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2.0
    z = np.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2.0
    x = np.copysign(x, m[2, 1] - m[1, 2])
    y = np.copysign(y, m[0, 2] - m[2, 0])
    z = np.copysign(z, m[1, 0] - m[0, 1])
    return float(x), float(y), float(z), float(w)


def robot_urdf(tool: Tool, folder: pathlib.Path, holder_m: float) -> str:
    """UR5e URDF with the tool holder and the tool's regions fixed to the flange."""
    holder = ('  <link name="tool_mount">\n'
              '    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" '
              'iyy="1e-5" iyz="0" izz="1e-5"/></inertial>\n'
              '    <visual><origin xyz="0 0 %.6g"/><geometry><cylinder radius="0.01" '
              'length="%.6g"/></geometry></visual>\n'
              '  </link>\n'
              '  <joint name="tool_mount_joint" type="fixed">\n'
              '    <parent link="flange"/><child link="tool_mount"/>\n'
              '    <origin xyz="0 0 %.6g" rpy="0 0 0"/>\n'
              '  </joint>\n' % (-holder_m / 2, holder_m, holder_m))
    return ur5e_urdf().replace('</robot>', holder + tool_links(tool, folder) + '</robot>')


class UR5eWithTool:
    """
    Robot and tool loaded into ``client`` (a pybullet BulletClient).

    :param client: the simulator connection (owned by the caller).
    :param tool: the validated tool.
    :param holder_m: length of the holder between flange and tool plate, m.
    :param base_position: robot base position in the world, m.
    """

    def __init__(self, client, tool: Tool, holder_m: float = 0.15,
                 base_position: Sequence[float] = (0.0, 0.0, 0.0),
                 folder: Optional[pathlib.Path] = None):
        self.client = client
        self.tool = tool
        self.base_position = np.asarray(base_position, dtype=float)
        self._tip = np.eye(4)
        self._tip[2, 3] = holder_m
        self._tmp = None
        if folder is None:
            self._tmp = tempfile.TemporaryDirectory(prefix='lifespan_sim_')
            folder = pathlib.Path(self._tmp.name)
        path = folder / 'ur5e_with_tool.urdf'
        path.write_text(robot_urdf(tool, folder, holder_m))
        # Self-collision stays off (pybullet's default): the tool is rigidly fixed to the
        # arm, and contacts with the robot's own links are not tool loads.
        self.body = client.loadURDF(str(path), basePosition=list(base_position),
                                    useFixedBase=True)
        names = [client.getJointInfo(self.body, j)[1].decode()
                 for j in range(client.getNumJoints(self.body))]
        self.joints = [names.index(n) for n in JOINTS]
        self.ft_joint = names.index('flange_ft_joint')
        self.mount_link = names.index('tool_mount_joint')
        self.tool_links = [names.index('tool_body_joint')]
        client.enableJointForceTorqueSensor(self.body, self.ft_joint, True)
        # The per-substep calls, looked up once (BulletClient wraps each attribute access).
        self._contact_points = client.getContactPoints
        self._joint_state = client.getJointState
        self._motors = client.setJointMotorControlArray
        self._aabb = client.getAABB
        self._link_state = client.getLinkState
        self._quaternion_matrix = client.getMatrixFromQuaternion
        self._position_control = client.POSITION_CONTROL
        lower = [client.getJointInfo(self.body, j)[8] for j in self.joints]
        upper = [client.getJointInfo(self.body, j)[9] for j in self.joints]
        self._limits = (np.array(lower), np.array(upper))

    def _link_frame(self, link: int):
        """World (position (3,), rotation (3, 3), centre of mass (3,)) of a link."""
        state = self.client.getLinkState(self.body, link, computeForwardKinematics=True)
        rot = np.array(self.client.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        return np.array(state[4]), rot, np.array(state[0])

    def flange_to_tool(self) -> Tuple[np.ndarray, np.ndarray]:
        """
        Return ``(R, offset)``: v_tool = R v_flange, and the tool origin in the flange frame.

        The flange frame is the F/T joint's: :meth:`flange_wrench` is expressed in it.
        """
        p_f, r_f, _ = self._link_frame(self.ft_joint)
        p_t, r_t, _ = self._link_frame(self.mount_link)
        return r_t.T @ r_f, r_f.T @ (p_t - p_f)

    def carried_mass(self) -> MassProperties:
        """Return the mass and centre of mass (tool frame) of what the F/T joint carries."""
        p_t, r_t, _ = self._link_frame(self.mount_link)
        mass, moment = 0.0, np.zeros(3)
        for link in (self.ft_joint, self.mount_link, *self.tool_links):
            m = self.client.getDynamicsInfo(self.body, link)[0]
            _, _, com = self._link_frame(link)
            mass += m
            moment += m * (r_t.T @ (com - p_t))
        return MassProperties(mass, moment / mass)

    def set_tool_broken(self, broken: bool) -> None:
        """
        Break the tool (True: it touches nothing any more, and shows dark red) or mend it.

        A broken tool is modelled as lost whole: its collisions go, so it pushes nothing
        and takes no load. The stub a real tool leaves on the mount and the mass that
        falls off are not modelled. Bullet's defaults for a dynamic link (group 1, mask
        all) are restored on mending.
        """
        group, mask = (0, 0) if broken else (1, -1)
        rgba = (0.35, 0.05, 0.05, 0.4) if broken else (0.85, 0.45, 0.1, 1.0)
        for link in self.tool_links:
            self.client.setCollisionFilterGroupMask(self.body, link, group, mask)
            self.client.changeVisualShape(self.body, link, rgbaColor=rgba)

    def set_tool_friction(self, mu: float) -> None:
        """Set the lateral friction coefficient of the tool."""
        for link in self.tool_links:
            self.client.changeDynamics(self.body, link, lateralFriction=float(mu))

    def reset_joints(self, q: Sequence[float]) -> None:
        """Teleport the joints (and hold them there)."""
        for j, qi in zip(self.joints, q):
            self.client.resetJointState(self.body, j, float(qi))
        self.hold(q)

    def hold(self, q: Sequence[float]) -> None:
        """Position-control the joints to ``q`` with UR's torque limits."""
        self._motors(self.body, self.joints, self._position_control,
                     targetPositions=q.tolist() if isinstance(q, np.ndarray) else list(q),
                     forces=_EFFORT, positionGains=_KP, velocityGains=_KD)

    def joint_positions(self) -> np.ndarray:
        """Return the current joint angles, rad."""
        return np.array([s[0] for s in self.client.getJointStates(self.body, self.joints)])

    def ik(self, position: Sequence[float], rotation: np.ndarray = DOWN_FORWARD,
           rest: Optional[Sequence[float]] = None) -> np.ndarray:
        """
        Solve for joint angles that put the tool frame at ``position``, ``rotation``.

        The closed-form solution nearest ``rest`` (the previous configuration) first
        (:func:`~lifespan_sim.ur5e.nearest_ik`, exact to 1e-11 m, 0.2 ms); pybullet's solver
        (with ``rest`` as its rest pose) if none lies within the joint limits and 0.5 rad
        of ``rest`` (e.g. the ready pose from a far rest pose, or a target out of reach).
        """
        if rest is not None:
            target = np.eye(4)
            target[:3, :3] = rotation
            target[:3, 3] = np.asarray(position, dtype=float) - self.base_position
            q = nearest_ik(target, rest, self._tip, self._limits)
            if q is not None:
                return q
        kwargs = {}
        if rest is not None:
            kwargs = {'lowerLimits': self._limits[0].tolist(),
                      'upperLimits': self._limits[1].tolist(),
                      'jointRanges': (self._limits[1] - self._limits[0]).tolist(),
                      'restPoses': list(rest)}
        q = self.client.calculateInverseKinematics(
            self.body, self.mount_link, list(position), rotation_to_quaternion(rotation),
            maxNumIterations=200, residualThreshold=1e-6, **kwargs)
        return np.asarray(q[:6])

    def tool_pose(self) -> Tuple[np.ndarray, np.ndarray]:
        """Return the world position (3,) and rotation (3, 3) of the tool frame."""
        state = self._link_state(self.body, self.mount_link, computeForwardKinematics=True)
        rot = np.array(self._quaternion_matrix(state[5])).reshape(3, 3)
        return np.array(state[4]), rot

    def tool_lowest_z(self) -> float:
        """Return the lowest world z of the tool's bounding box (Bullet's, with margins), m."""
        aabb, body = self._aabb, self.body
        return min(aabb(body, link)[0][2] for link in self.tool_links)

    def record_contacts(self, recorder: ContactRecorder, time: float) -> None:
        """Add every contact on the tool now to ``recorder`` (see :meth:`recorder`)."""
        recorder.add(time, self.tool_pose,
                     [c for c in self._contact_points(bodyA=self.body) if c[2] != self.body])

    def recorder(self, out_of_plane_as_solved: bool = True) -> ContactRecorder:
        """Return a recorder of this tool's contacts (points snapped onto its outline)."""
        return ContactRecorder(self.tool_links, self.tool.solid, out_of_plane_as_solved)

    def flange_wrench(self) -> np.ndarray:
        """Return the reaction wrench (fx, fy, fz, mx, my, mz) at the flange joint (raw)."""
        return np.array(self.raw_flange_wrench())

    def raw_flange_wrench(self) -> tuple:
        """Return :meth:`flange_wrench` as pybullet gives it (a tuple: no array per call)."""
        return self._joint_state(self.body, self.ft_joint)[2]

    def close(self) -> None:
        """Remove the temporary URDF and meshes."""
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None
